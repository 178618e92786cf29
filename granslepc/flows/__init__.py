"""Steady uniform flows (section 3): shooting on the slip velocity, the inverse map (h, nubar) -> (theta, nu0(0)), the
atlas and the guess tables."""
