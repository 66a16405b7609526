"""Importers of the logs real rigs write, to the canonical identify CSV.

``python -m furuta_pin.io convert SRC --format FORMAT --out LOG.csv [--rig NAME] ...``
(docs/identification_real.md). Formats: ``qube_tdms`` (:mod:`.tdms`), ``ntnu_csv``
(:mod:`.ntnu`), ``plotjuggler_ros2`` (:mod:`.plotjuggler`). The steps, one module
each: glitches (:mod:`.glitches`), resampling (:mod:`.resample`), the pendulum's zero
(:mod:`.zero`), encoder directions (:mod:`.signs`), voltage to torque (:mod:`.voltage`),
the writer (:mod:`.canonical`); :func:`furuta_pin.io.convert.convert` runs them.
"""
