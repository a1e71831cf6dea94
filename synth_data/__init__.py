"""synth_data: the simulated world that knows the truth.

It builds the humanoid (:mod:`synth_data.bodies`, :mod:`synth_data.humanoid`), the camera
rig (:mod:`synth_data.rig`), the renderer (:mod:`synth_data.render`) and writes takes
(:mod:`synth_data.take`). System code in :mod:`dancebench` never imports this package.
"""

__version__ = "0.1.0"
