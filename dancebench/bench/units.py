"""The bench's units of work: one recording, capture, model, analysis, dance or score each.

Each ``*_unit(args)`` takes a tuple of plain values (so that it pickles to a worker
process or a Dask worker), builds its stage's cache entry or reuses it
(:class:`~dancebench.bench.cache.StageCache`) and returns ``(entry, reused)``;
:func:`score_unit` scores one world. :class:`dancebench.bench.pipeline.Pipeline` maps
them over the worlds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dancebench.audio import analyze
from dancebench.audio.outputs import analyze_file
from dancebench.bench import scoring
from dancebench.bench.cache import StageCache
from dancebench.capture.run import capture_take
from dancebench.motion.pipeline import synthesize_audio, train_model
from dancebench.motion.selection import RULES, SATURATION_FRACTION, STATE_RANGE
from synth_data.scenarios import generate


def run_unit(cache_root, fresh, stage, key, build):
    """Build or reuse one cache entry; returns ``(entry, reused)``."""
    cache = StageCache(cache_root, fresh=fresh)
    entry = cache.run(stage, key, build)
    return entry, bool(cache.hits)


def generate_unit(args):
    """One recording of a world written by the world (``synth_data.scenarios.generate``)."""
    cache_root, fresh, key, scenario, world, seed, options = args

    def build(d):
        generate(scenario, preset=world, seed=seed, out=d / "data", progress=False,
                 workers=1, **options)

    return run_unit(cache_root, fresh, "generate", key, build)


def capture_unit(args):
    """One take captured by one tracker (from the first tracker's detections, if given)."""
    cache_root, fresh, key, take_dir, config, detections = args

    def build(d):
        capture_take(take_dir, d, config=config, detections=detections, progress=False)

    return run_unit(cache_root, fresh, "capture", key, build)


def train_unit(args):
    """The figure and genre models of one world from its captured training takes."""
    cache_root, fresh, key, pairs, music, motion, audio = args

    if "n_states" in motion:
        states = range(int(motion["n_states"]), int(motion["n_states"]) + 1)
    else:
        states = range(int(motion.get("min_states", STATE_RANGE[0])),
                       int(motion.get("max_states", STATE_RANGE[-1])) + 1)
    fraction = float(motion.get("saturation_fraction", SATURATION_FRACTION))
    rule = str(motion.get("state_rule", RULES[0]))

    def build(d):
        train_model(pairs, d / "model", states=states, rule=rule, fraction=fraction,
                    genre_options=audio, music=music)

    return run_unit(cache_root, fresh, "train", key, build)


def audio_unit(args):
    """One recording analysed (our beats; genre with the model)."""
    cache_root, fresh, key, audio_path, model = args

    def build(d):
        # Warm the compiled kernels (numba) so the speed figures exclude compilation.
        warm = np.random.default_rng(0).normal(size=4 * 16000) * 0.1
        analyze(warm, 16000)
        analyze_file(audio_path, d, model=model)

    return run_unit(cache_root, fresh, "audio", key, build)


def synthesize_unit(args):
    """One dance to one music track with one world's model."""
    cache_root, fresh, key, track_dir, model, switch, align, video = args

    def build(d):
        synthesize_audio(Path(track_dir) / "audio.wav", model, d, switch=switch, align=align,
                         video=video)

    return run_unit(cache_root, fresh, "synthesize", key, build)


def score_unit(args):
    """Score one world into its report folder; returns ``(metrics, speed, sections)``."""
    out, takes, tracks, recordings, captures, model, audio, synths, plugins = args
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    metrics, speed, sections = {}, {}, []
    for m, v, s in (scoring.score_tracking(takes, captures, out, plugins=plugins),
                    scoring.score_audio(recordings, audio, model, out, plugins=plugins),
                    scoring.score_motion(takes, captures, model, out),
                    scoring.score_synthesis(takes, tracks, synths, model, out)):
        metrics.update(m)
        speed.update(v)
        sections.append(s)
    return metrics, speed, sections
