"""Gaits: the periodic fixed gaits (tripod, ripple, wave) and the restrictedness free gait."""
