"""Tolerances and thresholds, in one place (DESIGN §2)."""

from __future__ import annotations

EPS_Q = 1e-6
"""A projector coordinate is valid where q > EPS_Q."""

EPS_M = 1e-6
"""The sphere map falls back to the rim where m < EPS_M."""

EPS_N = 1e-12
"""A normal shorter than this (after the scaled normal matrix) counts as zero: not valid."""

EPS_N2_GLSL = 1e-24
"""EPS_N squared, as the shaders compare squared lengths."""

EPS_RIM = 1e-15
"""The rim fallback's direction counts as zero below this length (1e-30 squared in GLSL)."""
