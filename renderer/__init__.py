"""Texgen renderer: float64 texgen math, loading, GL drawing and encoding."""
