"""Score every stage of a bench run against the world's truth, for the report.

Each ``score_*`` function reads stage outputs and truth and returns three things: the
flat metrics it adds (dotted names, see :mod:`dancebench.bench.pipeline`), which depend
only on the seed and the settings; the speed figures (frames/s, times real time), which
depend on the machine and so are kept out of ``metrics.json``; and a report
:class:`~dancebench.bench.report.Section` whose figures it has written into the report
directory. The scores themselves come from :mod:`dancebench.metrics`; this module only
gathers, names and tabulates them.
"""

from dancebench.bench.scoring.audio import audio_scores, score_audio
from dancebench.bench.scoring.capture import detection_scores, score_tracking
from dancebench.bench.scoring.motion import score_motion, score_synthesis

__all__ = ["audio_scores", "detection_scores", "score_audio", "score_motion", "score_synthesis",
           "score_tracking"]
