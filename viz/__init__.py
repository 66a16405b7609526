"""Visualisation of furuta_pin (imported as ``furuta_pin.viz``): meshcat views of a run.

* :mod:`~furuta_pin.viz.scene`: the rig's URDF visuals in meshcat through
  Pinocchio's ``MeshcatVisualizer``, with a tip trail, a torque bar and the
  controller mode as the pendulum's colour;
* :mod:`~furuta_pin.viz.live`: a meshcat server on localhost and a run streamed
  to it in real time (``python -m furuta_pin.sim --meshcat``);
* :mod:`~furuta_pin.viz.replay`: a self-contained, offline HTML animation of a
  run (``--html out.html``);
* :mod:`~furuta_pin.viz.cli`: ``python -m furuta_pin.viz replay|plot sim.csv``,
  and the view flags of the simulator's command line.

Importing this package imports neither meshcat nor its submodules: meshcat is
loaded when a view is made (:func:`furuta_pin.viz.scene.import_meshcat`).
"""
