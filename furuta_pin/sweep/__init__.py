"""``python -m furuta_pin.sweep``: success maps, regions of attraction and Monte Carlo from the command line.

The work is :mod:`furuta_pin.sim.sweeps`; this package is its command line only.
"""
