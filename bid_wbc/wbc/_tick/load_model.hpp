// Pinocchio's model from its text serialization (pinocchio.Model.saveToString): a translation
// unit of its own, so that the serialization headers compile beside the others.
#pragma once
#include <string>

#include <pinocchio/multibody.hpp>

namespace bid_wbc_tick {
void load_model(pinocchio::Model& model, const std::string& text);
}
