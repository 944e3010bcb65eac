"""Figures. Each function takes plain results (arrays, fit objects) and returns a matplotlib Figure."""
