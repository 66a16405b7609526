"""The checked-in URDFs of the preset rigs (package data of ``furuta_pin.urdf``).

Regenerate them with ``python -m furuta_pin.description --write-presets urdf``;
``tests/test_description.py`` proves that the files equal the generator's output.
"""
