#include "load_model.hpp"

#include <pinocchio/serialization.hpp>

namespace bid_wbc_tick {
void load_model(pinocchio::Model& model, const std::string& text) { model.loadFromString(text); }
}  // namespace bid_wbc_tick
