"""World cards: the paper's world, the family's ranges, one world per seed, dancers."""

import copy
import json

import numpy as np
import pytest

from synth_data import family, music, scenarios
from synth_data.bodies import (
    DEFAULT_HEIGHT_M,
    HEIGHT_RANGE_M,
    LIMB_SCALE_RANGE,
    LIMBS,
    body_spec,
    default_body_spec,
    draw_body_spec,
)
from synth_data.dances import plant_feet
from synth_data.errors import InputError
from synth_data.humanoid import Humanoid
from synth_data.rig import make_rig
from synth_data.skeleton import Skeleton

#: Seeds of the property loops (report-seed range: the family is what the bench sees).
SEEDS = range(10000, 10200)
#: A tiny take: 2 s at 10 fps (long enough for a repetition of up to 6 s to start).
TINY = {"preset": "smoke", "duration_s": 2.0, "fps": 10.0}
#: Points on the rims of the view cylinder every camera of the family must see.
_RIM = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
VIEW_CYLINDER = np.concatenate([
    np.column_stack([family.VIEW_RADIUS_M * np.cos(_RIM), family.VIEW_RADIUS_M * np.sin(_RIM),
                     np.full(len(_RIM), z)]) for z in (0.0, family.VIEW_TOP_M)])
#: Rest ankle height of the default body (m).
ANKLE_REST_M = 0.07


def _joint(spec, name):
    return next(j for j in spec["joints"] if j["name"] == name)


def test_paper_card_is_the_papers_world():
    card = family.world_card(None, "paper")
    salsa, belly = card["genres"]["salsa"], card["genres"]["belly"]
    assert (salsa["beats"], salsa["key_poses"]) == (8, {"lower": 13, "upper": 12, "torso": 14})
    assert (belly["beats"], belly["key_poses"]) == (3, {"lower": 6, "upper": 8, "torso": 5})
    assert (salsa["bpm"], belly["bpm"]) == (185.0, 134.0)
    assert salsa["tempo_spread"] == belly["tempo_spread"] == 0.03
    for entry in (salsa, belly):
        assert entry["hold_share"] == 0.5 and entry["style"] is None and entry["drift"] == 0.0
        assert entry["figure_seed"] is None  # the designed figure
    assert card["rig"] is None and card["dancer"] == "default"
    assert card["unknown"] == {"style": None, "bpm": None}
    assert family.world_card(3, "paper")["genres"] == card["genres"]  # no draw from the seed


def test_family_draws_stay_in_their_ranges():
    beats, holds, cameras, unknown, groups = set(), [], set(), set(), set()
    for seed in SEEDS:
        card = family.world_card(seed)
        assert json.loads(json.dumps(card)) == card  # JSON-ready
        for entry in card["genres"].values():
            assert entry["beats"] in family.BEATS_PER_FIGURE
            assert family.TEMPO_BPM[0] <= entry["bpm"] <= family.TEMPO_BPM[1]
            repetition = 60.0 * entry["beats"] / entry["bpm"]
            assert family.REPETITION_S[0] - 1e-9 <= repetition <= family.REPETITION_S[1] + 1e-9
            for k in entry["key_poses"].values():
                assert family.KEY_POSES[0] <= k <= family.KEY_POSES[1]
                assert repetition / k >= family.MIN_KEY_SPACING_S - 1e-9
            groups.add(tuple(entry["key_poses"].values()))
            assert 0.0 <= entry["hold_share"] <= family.HOLD_SHARE[1]
            assert 0.0 <= entry["drift"] <= family.DRIFT_DEPTH[1]
            assert isinstance(entry["style"], dict)
            beats.add(entry["beats"])
            holds.append(entry["hold_share"])
        rig = card["rig"]
        n = rig["n_cameras"]
        assert family.N_CAMERAS[0] <= n <= family.N_CAMERAS[1]
        for key, (lo, hi) in (("radius_m", family.CAMERA_RADIUS_M),
                              ("heights_m", family.CAMERA_HEIGHT_M),
                              ("fov_deg", family.CAMERA_FOV_DEG)):
            assert len(rig[key]) == n and all(lo <= v <= hi for v in rig[key])
        # the dancer's body, head and steps (the view cylinder) in every view
        uv = make_rig(width=640, height=480, **rig).project(VIEW_CYLINDER)
        assert np.all((uv >= 0) & (uv <= [640, 480]))
        gaps = np.diff(np.sort(rig["azimuths_deg"] + [min(rig["azimuths_deg"]) + 360.0]))
        assert gaps.max() < 2 * 360.0 / n  # around the dancer, no side left out
        cameras.add(n)
        unknown.add(card["unknown"]["style"])
        assert family.TEMPO_BPM[0] <= card["unknown"]["bpm"] <= family.TEMPO_BPM[1]
    # the family is wide: every beat count, both rig extremes, every unknown style,
    # figures with no holds and with holds
    assert beats == set(family.BEATS_PER_FIGURE)
    assert {family.N_CAMERAS[0], family.N_CAMERAS[1]} <= cameras
    assert unknown == set(music.UNKNOWN_STYLES)
    assert 0.1 < np.mean(np.array(holds) == 0.0) < 0.5 and max(holds) > 0.5
    assert len(groups) > 100  # key-pose counts drawn independently per group


def test_same_seed_same_card_other_seed_differs():
    assert family.world_card(10007) == family.world_card(10007)
    assert family.world_card(10007) != family.world_card(10008)


@pytest.mark.parametrize("seed", [10000, 10001])
def test_every_scenario_of_a_seed_shares_its_card(seed):
    made = {name: scenarios.build(name, seed=seed, **TINY)
            for name in ("salsa-train", "salsa-test", "belly-train", "belly-test", "mixed",
                         "tempo-ramp", "unknown", "salsa-music", "belly-music")}
    card = family.world_card(seed)
    assert all(m.card == card for m in made.values())
    for genre in ("salsa", "belly"):
        train, test = made[f"{genre}-train"], made[f"{genre}-test"]
        entry = card["genres"][genre]
        truth = {"beats": entry["beats"], **entry["key_poses"], "hold_share": entry["hold_share"]}
        assert train.keyposes == test.keyposes == {genre: truth}
        for take in (train, test):
            assert abs(take.config["bpm"] / entry["bpm"] - 1) <= entry["tempo_spread"]
            assert take.rig_options == card["rig"]
        assert train.body_spec != test.body_spec  # a dancer per take
    assert made["unknown"].config["style"] == card["unknown"]["style"]
    assert made["unknown"].genres[0][2] == "none"


def test_card_option_picks_the_paper_or_rejects_an_unknown_card():
    paper = scenarios.build("belly-train", seed=10000, card="paper", **TINY)
    assert paper.keyposes == {"belly": {"beats": 3, "lower": 6, "upper": 8, "torso": 5,
                                        "hold_share": 0.5}}
    assert paper.body_spec is None and paper.rig_options is None
    assert paper.card["card"] == "paper"
    with pytest.raises(InputError, match="card 'wild' not one of family, paper"):
        scenarios.build("belly-train", seed=10000, card="wild", **TINY)
    with pytest.raises(InputError, match="needs a whole seed >= 0, got -1"):
        family.world_card(-1)


def _set(card, path, value):
    card = copy.deepcopy(card)
    *keys, last = path
    target = card
    for key in keys:
        target = target[key]
    target[last] = value
    return card


@pytest.mark.parametrize(("path", "value", "message"), [
    (("genres", "salsa", "beats"), 5, r"salsa.beats=5 not one of 2, 3, 4, 6, 8, 12, 16"),
    (("genres", "belly", "hold_share"), 0.7, r"belly.hold_share=0.7 outside its allowed "
                                             r"range 0-0.6"),
    (("genres", "salsa", "bpm"), 250.0, r"salsa.bpm=250.0 outside its allowed range 60-200"),
    (("genres", "salsa", "key_poses", "lower"), 2, r"salsa.key_poses.lower=2 outside its "
                                                   r"allowed range 3-16"),
    (("genres", "belly", "key_poses", "upper"), 16, r"belly.key_poses.upper=16: key poses "
                                                    r"0.084 s apart at 134 BPM, allowed >= 0.15"),
    (("rig",), {"n_cameras": 9}, r"rig.n_cameras=9 outside its allowed range 4-8"),
    (("unknown", "style"), "polka", r"unknown.style='polka' not one of"),
    (("dancer",), "giant", r"dancer='giant' not one of family, default"),
])
def test_out_of_range_card_parameters_are_named_with_their_range(path, value, message):
    bad = _set(family.world_card(None, "paper"), path, value)
    with pytest.raises(InputError, match=message):
        family.check_card(bad)
    if path[0] == "genres":  # a factory checks the card it is given
        with pytest.raises(InputError, match=message):
            scenarios.get("belly-train").factory(scenarios.get_preset("smoke"),
                                                 np.random.default_rng(0), card=bad)


def test_rig_parameters_are_checked_per_camera():
    card = family.world_card(10000)
    n = card["rig"]["n_cameras"]
    bad = _set(card, ("rig", "fov_deg"), [90.0] * n)
    with pytest.raises(InputError, match=r"rig.fov_deg\[0\]=90.0 outside its allowed range 45-80"):
        family.check_card(bad)
    with pytest.raises(InputError, match=rf"rig.heights_m: expected {n} values"):
        family.check_card(_set(card, ("rig", "heights_m"), [1.0]))


# ---------------------------------------------------------------- dancers
def test_default_body_is_body_spec_without_arguments():
    assert body_spec() == default_body_spec()
    assert default_body_spec()["name"] == "default"
    assert default_body_spec()["height_m"] == pytest.approx(1.75)


@pytest.mark.parametrize("seed", range(5))
def test_drawn_dancers_have_the_drawn_height_and_limb_ratios(seed):
    spec = draw_body_spec(seed)
    height = spec["height_m"]
    assert HEIGHT_RANGE_M[0] <= height <= HEIGHT_RANGE_M[1]
    s = height / DEFAULT_HEIGHT_M
    default = default_body_spec()
    ratios = {
        "thigh": _joint(spec, "l_knee")["offset"][2] / _joint(default, "l_knee")["offset"][2],
        "shin": _joint(spec, "r_ankle")["offset"][2] / _joint(default, "r_ankle")["offset"][2],
        "upper_arm": _joint(spec, "l_elbow")["offset"][2] / _joint(default, "l_elbow")["offset"][2],
        "forearm": _joint(spec, "r_wrist")["offset"][2] / _joint(default, "r_wrist")["offset"][2],
        "hip_width": _joint(spec, "l_hip")["offset"][1] / _joint(default, "l_hip")["offset"][1],
        "shoulder_width": (_joint(spec, "r_shoulder")["offset"][1]
                           / _joint(default, "r_shoulder")["offset"][1]),
    }
    assert set(ratios) == set(LIMBS)
    for ratio in ratios.values():
        assert LIMB_SCALE_RANGE[0] - 1e-9 <= ratio / s <= LIMB_SCALE_RANGE[1] + 1e-9
    assert len({round(r / s, 6) for r in ratios.values()}) == len(LIMBS)  # independent ratios
    # standing height: pelvis + trunk + head + crown; ankles at the scaled rest height
    skeleton = Skeleton(spec)
    positions = Humanoid(skeleton).positions(skeleton.rest_pose()[None])[0][0]
    head = positions[skeleton.joint_index("head"), 2]
    assert head + s * 0.10 == pytest.approx(height, abs=1e-9)
    ankle = positions[skeleton.joint_index("l_ankle"), 2]
    assert ankle == pytest.approx(s * ANKLE_REST_M, abs=1e-9)
    assert [d["limits"] for d in spec["dofs"]] == [d["limits"] for d in default["dofs"]]


def test_a_drawn_dancer_keeps_its_feet_on_the_floor():
    take = scenarios.build("salsa-train", seed=10002, **TINY)
    skeleton = Skeleton(take.body_spec)
    ankles = [skeleton.joint_index("l_ankle"), skeleton.joint_index("r_ankle")]
    humanoid = Humanoid(skeleton)
    rest = humanoid.positions(skeleton.rest_pose()[None])[0][0, ankles, 2].min()
    low = humanoid.positions(take.angles)[0][:, ankles, 2].min(axis=1)
    np.testing.assert_allclose(low, rest, atol=1e-9)
    np.testing.assert_array_equal(plant_feet(skeleton, take.angles), take.angles)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"height_m": 2.2}, r"dancer height_m=2.2 outside the family's range 1.5-1.95"),
    ({"limb_scale": {"thigh": 1.3}}, r"limb_scale\['thigh'\]=1.3 outside the family's range "
                                     r"0.9-1.1"),
    ({"limb_scale": {"tail": 1.0}}, r"unknown limbs \['tail'\]"),
])
def test_out_of_range_dancers_are_rejected(kwargs, message):
    with pytest.raises(InputError, match=message):
        body_spec(**kwargs)


def test_a_family_whose_cameras_cannot_see_the_dancer_is_rejected(monkeypatch):
    monkeypatch.setattr(family, "CAMERA_FOV_DEG", (20.0, 25.0))
    with pytest.raises(InputError, match=r"needs a field of view of \d+\.\d degrees to see the "
                                         r"view cylinder; CAMERA_FOV_DEG allows 20-25"):
        family.world_card(10000)
