"""Visualisation of furuta_pin (imported as ``furuta_pin.viz``)."""
