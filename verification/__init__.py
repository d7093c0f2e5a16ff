"""Verification before simulation: gain conditions and settling-time bounds.

Numbers only: this package imports nothing from `ftcontrol` (the simulation side).
"""
