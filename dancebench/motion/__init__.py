"""Motion models and synthesis (Ofli et al., ICASSP 2008, Sec. 3-4).

- :mod:`dancebench.motion.figures` -- three left-to-right full-covariance HMMs per dance
  figure (torso, upper, lower) trained on captured angles; array + JSON storage;
- :mod:`dancebench.motion.selection` -- the state sweep of the paper's Figure 4 and the
  number of states: one per held pose (default) or where the likelihood saturates;
- :mod:`dancebench.motion.timing` -- each figure's length in beats and tempo from
  detected beats;
- :mod:`dancebench.motion.synthesis` -- figures scheduled on the beats of new music,
  postures from the coupled HMMs, smooth trajectories;
- :mod:`dancebench.motion.pipeline` -- the ``train`` and ``synthesize`` stages on files
  (takes and captures to a model folder; music and a model to motion, BVH and video).
"""
