"""What every scenario factory shares: its world card, its options, its random streams.

Options (``--set KEY=VALUE``) arrive as strings or JSON values and are converted and
checked here; held-out streams are derived from, and independent of, a seed's training
stream.

Offers :func:`world_of`, :func:`option_float`, :func:`option_bool`, :func:`no_more_options`,
:func:`held_out_stream`, :func:`typical_tempo` and :func:`section_tempo`.
"""

from __future__ import annotations

import numpy as np

from synth_data import family
from synth_data.errors import InputError
from synth_data.tempo import tempo_curve

#: A ``ramp`` tempo curve of a performance ends this many times faster than it starts.
RAMP_END = 1.1
#: Spawn key of the held-out (``*-test``) streams.
HELD_OUT_KEY = 7919


def world_of(card):
    """The world card a factory was given: a card dict, ``"paper"`` or None (the paper's)."""
    if card is None or card == "paper":
        return family.world_card(None, "paper")
    if isinstance(card, str):
        raise InputError(f"option card={card!r}: a factory needs the drawn card of a seed "
                         f"(synth_data.family.world_card(seed, {card!r})), or 'paper'; "
                         f"scenarios.generate and build draw it from the seed")
    return family.check_card(card)


def option_float(options, key, default):
    """Pop option ``key`` from ``options`` as a float (``default`` when absent)."""
    value = options.pop(key, default)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"option {key}={value!r}: expected a number") from None


def option_bool(options, key, default):
    """Pop option ``key`` from ``options`` as a boolean (true/false, yes/no, on/off, 1/0)."""
    value = options.pop(key, default)
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("1", "true", "yes", "on"):
        return True
    if text in ("0", "false", "no", "off"):
        return False
    raise InputError(f"option {key}={value!r}: expected true or false")


def no_more_options(options, scenario):
    """Refuse the options a scenario left unread, naming them."""
    if options:
        raise InputError(f"scenario {scenario!r}: unknown options {sorted(options)}")


def held_out_stream(rng, *key):
    """An independent stream derived from ``rng`` (default: for the held-out test takes)."""
    return np.random.default_rng(np.random.SeedSequence(int(rng.integers(2**63)),
                                                        spawn_key=key or (HELD_OUT_KEY,)))


def typical_tempo(genre, rng, card):
    """A take's tempo of a dance genre: the card's typical tempo within its spread."""
    entry = card["genres"][genre]
    spread = entry["tempo_spread"]
    return entry["bpm"] * (1 + rng.uniform(-spread, spread))


def section_tempo(kind, bpm, duration_s, entry, rng):
    """The tempo curve of a take or section: ``kind``, a drift of the card's depth."""
    if kind == "drift":
        return tempo_curve("drift", bpm, duration_s, depth=entry["drift"], rng=rng)
    return tempo_curve(kind, bpm, duration_s, end_bpm=RAMP_END * bpm)
