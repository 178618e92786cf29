"""Independent checks of the derivation (sampled derivatives of the operator)."""
