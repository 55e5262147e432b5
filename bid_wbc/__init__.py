"""bid-wbc: BID running template, whole-body QP, simulation and Meshcat views."""
__version__ = "0.1.0"
