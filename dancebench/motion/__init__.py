"""Motion models and synthesis (Ofli et al., ICASSP 2008, Sec. 3-4).

- :mod:`dancebench.motion.features` -- each body group's HMM observations (the torso in
  the frame of the repetition's start, the limbs' angles);
- :mod:`dancebench.motion.repetitions` -- labelled repetitions, their denoised mean over
  figure phase, its moves and holds;
- :mod:`dancebench.motion.hmm` -- one left-to-right full-covariance Gaussian HMM;
- :mod:`dancebench.motion.figures` -- three such HMMs per dance figure (torso, upper,
  lower) trained on captured angles; array + JSON storage;
- :mod:`dancebench.motion.selection` -- the state sweep of the paper's Figure 4 and the
  number of states: one per held pose (default) or where the likelihood saturates;
- :mod:`dancebench.motion.timing` -- each figure's length in beats and tempo from
  detected beats;
- :mod:`dancebench.motion.schedule` -- figures placed on the beats of new music by genre;
  ``timeline.csv``;
- :mod:`dancebench.motion.path` -- postures from the coupled HMMs, a spline path timed by
  holds and eased moves;
- :mod:`dancebench.motion.synthesis` -- the dance: schedule, path and beat alignment;
- :mod:`dancebench.motion.pipeline` -- the ``train`` and ``synthesize`` stages on files
  (takes and captures to a model folder; music and a model to motion, BVH and video).
"""
