"""Identification from measured logs (see docs/identification.md)."""
