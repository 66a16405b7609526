"""Ports of the public QUBE-Servo 2 models, written for docs/peers.md and tests/test_peers.py.

Each module holds one peer's equations of motion, ported by hand from its published
file (the module docstring cites repository, commit and path). No peer code is copied.
"""
