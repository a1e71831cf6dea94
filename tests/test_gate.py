import json
import math

import pytest

from dancebench.bench import baseline as bench_baseline
from dancebench.bench import gate, gate_rules, stats
from dancebench.errors import InputError

SEEDS = [10000, 10001, 10002]
MPJPE = "tracking.salsa-test.apf.mpjpe_mm"
F = "audio.mixed.f_measure"


def world(i):
    """One world's metrics: every name the bench writes today, plus the new ones."""
    m = {}
    for take in ("salsa-train", "salsa-test", "belly-train", "belly-test"):
        for tracker, base in (("apf", 4.0), ("triangulate", 4.5)):
            p = f"tracking.{take}.{tracker}"
            m.update({f"{p}.n_frames": 120.0, f"{p}.mpjpe_mm": base + 0.1 * i,
                      f"{p}.mpjpe_median_mm": base, f"{p}.mpjpe_max_mm": 3 * base,
                      f"{p}.frames_over_50mm": 0.0, f"{p}.root_translation_mm": 2.0,
                      f"{p}.angle_error_deg": 1.8, f"{p}.frames_held": 0.0,
                      f"{p}.root_yaw_error_deg": 0.8, f"{p}.root_yaw_error_max_deg": 2.0,
                      f"{p}.lost_run_max_s": 0.0, f"{p}.n_turns": 0.0,
                      f"{p}.turn_recovery_max_s": float("nan")})
            m.update({f"{p}.angle_error_deg_{g}": 1.5 + 0.05 * i
                      for g in ("torso", "upper", "lower")})
        m.update({f"detection.{take}.recall": 0.98, f"detection.{take}.precision": 0.99,
                  f"detection.{take}.px_error_median": 0.6 + 0.01 * i,
                  f"detection.{take}.px_error_p95": 1.5, f"detection.{take}.n_visible": 900.0,
                  f"detection.{take}.n_detections": 890.0, f"detection.{take}.n_ignored": 3.0})
    for track in ("salsa-test", "belly-test", "mixed", "tempo-ramp", "unknown"):
        for prefix in (f"audio.{track}", f"audio.{track}.librosa"):
            m.update({f"{prefix}.f_measure": 0.97 - 0.01 * i, f"{prefix}.cmlt": 0.9,
                      f"{prefix}.amlt": 0.95, f"{prefix}.cemgil": 0.8, f"{prefix}.trim_s": 5.0,
                      f"{prefix}.reference_bpm": 120.0, f"{prefix}.estimated_bpm": 121.0,
                      f"{prefix}.tempo_error_bpm": -1.0, f"{prefix}.acc1": 1.0,
                      f"{prefix}.acc2": 1.0, f"{prefix}.local_tempo_within": 0.95})
        delay = 1.0 + 0.1 * i if track == "mixed" else float("nan")
        m.update({f"genre.{track}.window_accuracy": 0.96, f"genre.{track}.unknown_rate": 0.0,
                  f"genre.{track}.n_windows": 30.0, f"genre.{track}.n_changes": 1.0,
                  f"genre.{track}.max_change_delay_s": delay})
    for fig in ("salsa", "belly"):
        p = f"motion.{fig}"
        for g in ("torso", "upper", "lower"):
            m[f"{p}.states_{g}"] = 10.0
            m[f"{p}.state_count_error_{g}"] = float(i % 2)
        m.update({f"{p}.beats_per_figure": 8.0, f"{p}.beats_per_figure_error": 0.0,
                  f"{p}.bpm": 150.0, f"{p}.bpm_rel_error": 0.001, f"{p}.train_repetitions": 6.0,
                  f"{p}.model_rms_deg": 5.0 + 0.2 * i, f"{p}.spread_rms_deg": 4.0})
    for track in ("mixed", "tempo-ramp"):
        p = f"synthesis.{track}"
        m.update({f"{p}.figure_accuracy": 0.95, f"{p}.boundary_offset_median_ms": 12.0,
                  f"{p}.boundary_offset_p95_ms": 40.0, f"{p}.tempo_ratio_median": 1.0,
                  f"{p}.tempo_following_share": 0.9, f"{p}.beat_align_aist": 0.3 + 0.01 * i})
        m.update({f"{p}.beat_align_{k}": 0.5 for k in ("motion_to_music", "music_to_motion",
                                                        "harmonic_mean")})
    # the avatar idles to unknown music: no figure boundaries, no kinematic beats; in one
    # world it wrongly dances a figure
    m["synthesis.unknown.figure_accuracy"] = 1.0 - 0.1 * (i == 1)
    m.update({f"synthesis.unknown.beat_align_{k}": math.nan
              for k in ("motion_to_music", "harmonic_mean", "aist")})
    m["synthesis.unknown.beat_align_music_to_motion"] = 0.0
    if i == 1:
        m.update({"synthesis.unknown.boundary_offset_median_ms": 20.0,
                  "synthesis.unknown.tempo_following_share": 0.0})
    for take in ("salsa-train", "belly-train"):
        m.update({f"synthesis.{take}-truth.beat_align_{k}": 0.6
                  for k in ("motion_to_music", "music_to_motion", "harmonic_mean", "aist")})
    return m


def run_data(worlds=None, *, seeds=SEEDS, preset="smoke", card="family", paper=None):
    worlds = worlds or {str(s): world(i) for i, s in enumerate(seeds)}
    names = sorted(set().union(*worlds.values()))
    mean = {n: sum(w[n] for w in worlds.values() if n in w) / len(worlds) for n in names}
    data = {"schema": 2, "preset": preset, "card": card, "config": "reference",
            "seeds": list(seeds), "metrics": mean, "worlds": worlds}
    if paper is not None:
        data["paper"] = paper
    return data


def write(path, data):
    path.write_text(json.dumps(data))
    return path


def load(tmp_path, data, name="metrics.json"):
    return gate.load_run(write(tmp_path / name, data))


def planted(data, name, factor, seeds=None):
    """A copy of ``data`` with ``name`` multiplied by ``factor`` in the given worlds."""
    out = json.loads(json.dumps(data))
    for s in seeds or out["seeds"]:
        out["worlds"][str(s)][name] *= factor
    return out


def rows_by_name(result):
    return {r["name"]: r for r in result["rows"]}


def test_every_metric_the_bench_writes_is_gated_or_has_a_reason(tmp_path):
    run = load(tmp_path, run_data())
    base = bench_baseline.make_baseline(run)
    result = gate.check(run, base)
    assert result["ok"] and not result["unlisted"] and not result["invalid"]
    g = base["gates"]
    for name in (MPJPE, "detection.salsa-test.recall", "detection.belly-test.precision",
                 "detection.salsa-train.px_error_median", "motion.salsa.model_rms_deg",
                 "synthesis.mixed.boundary_offset_median_ms",
                 "synthesis.mixed.boundary_offset_p95_ms", "genre.mixed.max_change_delay_s",
                 "synthesis.mixed.beat_align_aist", "tracking.belly-test.triangulate.mpjpe_mm"):
        assert name in g, name
    for name in ("audio.mixed.librosa.f_measure", "synthesis.salsa-train-truth.beat_align_aist",
                 "genre.salsa-test.max_change_delay_s", "motion.salsa.spread_rms_deg",
                 "synthesis.unknown.beat_align_aist", "synthesis.unknown.tempo_following_share",
                 "tracking.salsa-test.apf.n_frames", "motion.salsa.states_lower"):
        assert name not in g and name in result["ungated"], name
    assert all(reason.strip() for _, reason in gate_rules.UNGATED)


def test_every_table_entry_is_used_by_a_metric_the_bench_writes():
    import fnmatch

    names = set(world(0)) | set(world(1))
    for pattern, *_ in gate_rules.UNGATED + gate_rules.GATE_RULES:
        assert any(fnmatch.fnmatchcase(n, pattern) for n in names), pattern


def test_every_rule_gates_a_metric_with_the_right_better_end():
    for pattern, rel, absolute in gate_rules.GATE_RULES:
        name = pattern.replace("*", "x")
        assert gate_rules.gate_rule(name) is not None, pattern
        lower = any(w in name for w in ("error", "_mm", "_ms", "_deg", "delay", "frames_over"))
        assert stats.direction(name) == ("lower" if lower else "higher"), pattern
        assert rel >= 0 and absolute >= 0


def test_thresholds_from_the_spread_over_worlds(tmp_path):
    worlds = {str(s): {MPJPE: v, F: f} for s, v, f in zip(SEEDS, (4.0, 4.1, 4.2),
                                                          (0.9, 0.5, 0.7), strict=True)}
    base = bench_baseline.make_baseline(load(tmp_path, run_data(worlds)))
    m = base["gates"][MPJPE]
    assert m["direction"] == "lower" and m["n"] == 3
    assert m["mean"] == pytest.approx(4.1) and m["worst"] == pytest.approx(4.2)
    assert m["spread"] == pytest.approx(0.1)
    # rule margin 5 % of the mean beats 3 standard errors (0.173)
    assert m["mean_threshold"] == pytest.approx(4.1 + 0.205)
    assert m["worst_threshold"] == pytest.approx(4.2 * 1.05)
    f = base["gates"][F]
    assert f["direction"] == "higher" and f["worst"] == pytest.approx(0.5)
    # a wide family: 3 standard errors (3 * 0.2 / sqrt 3) beat the rule margin
    assert f["mean_threshold"] == pytest.approx(0.7 - 3 * 0.2 / math.sqrt(3))
    assert f["worst_threshold"] == pytest.approx(0.5 - 0.025)


def test_byte_identical_rerun_passes_and_baseline_round_trips(tmp_path):
    path = write(tmp_path / "metrics.json", run_data())
    bpath = tmp_path / "baseline.json"
    base = gate.update_baseline(path, bpath)
    assert bench_baseline.load_baseline(bpath) == base
    result = gate.check(gate.load_run(path), bench_baseline.load_baseline(bpath))
    assert result["ok"]
    assert all(r["mean_margin"] >= 0 and r["worst_margin"] >= 0 for r in result["rows"])


@pytest.mark.parametrize("name", [MPJPE, "tracking.belly-train.triangulate.mpjpe_mm",
                                  "tracking.belly-test.apf.angle_error_deg_upper",
                                  "detection.salsa-test.px_error_median"])
def test_a_ten_percent_tracking_regression_fails(tmp_path, name):
    data = run_data()
    base = bench_baseline.make_baseline(load(tmp_path, data))
    worse = load(tmp_path, planted(data, name, 1.10), "worse.json")
    result = gate.check(worse, base)
    row = rows_by_name(result)[name]
    assert not result["ok"] and not row["ok"]
    assert row["worst_margin"] < 0 and "worst world" in row["note"]
    others = [r for r in result["rows"] if r["name"] != name]
    assert all(r["ok"] for r in others)


def test_a_wide_family_hides_the_regression_in_the_mean_not_in_the_worst_world(tmp_path):
    worlds = {str(s): {MPJPE: v} for s, v in zip(SEEDS, (4.0, 5.0, 9.0), strict=True)}
    base = bench_baseline.make_baseline(load(tmp_path, run_data(worlds)))
    result = gate.check(load(tmp_path, planted(run_data(worlds), MPJPE, 1.1), "w.json"), base)
    row = rows_by_name(result)[MPJPE]
    assert row["mean_margin"] >= 0 and row["worst_margin"] < 0 and not row["ok"]


def test_a_mean_regression_fails_though_the_worst_world_holds(tmp_path):
    worlds = {str(s): {MPJPE: v} for s, v in zip(SEEDS, (4.0, 4.1, 4.2), strict=True)}
    base = bench_baseline.make_baseline(load(tmp_path, run_data(worlds)))
    worse = {str(s): {MPJPE: v} for s, v in zip(SEEDS, (4.35, 4.4, 4.2), strict=True)}
    row = rows_by_name(gate.check(load(tmp_path, run_data(worse), "w.json"), base))[MPJPE]
    assert row["worst_margin"] >= 0 and row["mean_margin"] < 0 and not row["ok"]
    assert row["note"] == "mean past the threshold"


@pytest.mark.parametrize("name,factor", [
    ("detection.salsa-test.recall", 0.9), ("detection.salsa-test.px_error_median", 1.5),
    ("motion.salsa.model_rms_deg", 1.2), ("synthesis.mixed.boundary_offset_p95_ms", 1.5),
    ("genre.mixed.max_change_delay_s", 2.0), ("synthesis.tempo-ramp.beat_align_aist", 0.5)])
def test_new_rules_catch_their_regressions(tmp_path, name, factor):
    data = run_data()
    base = bench_baseline.make_baseline(load(tmp_path, data))
    result = gate.check(load(tmp_path, planted(data, name, factor), "w.json"), base)
    assert [r["name"] for r in result["rows"] if not r["ok"]] == [name]


def test_other_preset_card_or_seeds_are_refused_naming_both(tmp_path):
    base = bench_baseline.make_baseline(load(tmp_path, run_data()))
    with pytest.raises(InputError, match="preset 'default' but the baseline was made on "
                                         "preset 'smoke'"):
        gate.check(load(tmp_path, run_data(preset="default")), base)
    with pytest.raises(InputError, match="card 'paper' .* card 'family'"):
        gate.check(load(tmp_path, run_data(card="paper")), base)
    with pytest.raises(InputError, match=r"seeds \[10000, 10001, 10003\] .* seeds "
                                         r"\[10000, 10001, 10002\]"):
        gate.check(load(tmp_path, run_data(seeds=[10000, 10001, 10003])), base)


def test_development_seeds_are_refused(tmp_path):
    dev = load(tmp_path, run_data(seeds=[0, 1, 2]))
    with pytest.raises(InputError, match="seed 0 is a development seed"):
        bench_baseline.make_baseline(dev)
    base = bench_baseline.make_baseline(load(tmp_path, run_data()))
    with pytest.raises(InputError, match="seed 0 is a development seed"):
        gate.check(dev, dict(base, seeds=[0, 1, 2]))


def test_an_integer_beyond_any_float_is_not_a_finite_number(tmp_path):
    data = run_data()
    base = bench_baseline.make_baseline(load(tmp_path, data))
    (tmp_path / "big.json").write_text(json.dumps(data).replace(
        f'"{MPJPE}": 4.0', f'"{MPJPE}": 1{"0" * 400}', 1))
    row = rows_by_name(gate.check(gate.load_run(tmp_path / "big.json"), base))[MPJPE]
    assert not row["ok"] and "not a finite number in world 10000" in row["note"]


def test_unlisted_metric_fails_and_a_new_rule_metric_needs_a_baseline(tmp_path):
    data = run_data()
    base = bench_baseline.make_baseline(load(tmp_path, data))
    new = json.loads(json.dumps(data))
    new["worlds"]["10001"]["tracking.salsa-test.apf.wobble"] = 1.0
    new["metrics"]["audio.rock.f_measure"] = 0.9  # a gate rule matches, the baseline lacks it
    result = gate.check(load(tmp_path, new), base)
    assert not result["ok"] and all(r["ok"] for r in result["rows"])
    assert result["unlisted"] == ["audio.rock.f_measure", "tracking.salsa-test.apf.wobble"]
    with pytest.raises(InputError, match=r"1 metric\(s\) neither gated nor listed .*wobble"):
        bench_baseline.make_baseline(load(tmp_path, planted(new, F, 1.0)))


@pytest.mark.parametrize("value", [-math.inf, math.inf, math.nan, -5.0, True, None, "4.0"])
def test_nonsense_tracking_error_fails(tmp_path, value):
    data = run_data()
    base = bench_baseline.make_baseline(load(tmp_path, data))
    bad = json.loads(json.dumps(data))
    bad["worlds"]["10002"][MPJPE] = value
    if isinstance(value, str | bool):
        with pytest.raises(InputError, match=f"world 10002: metric '{MPJPE}' is "):
            load(tmp_path, bad)
        return
    result = gate.check(load(tmp_path, bad), base)
    row = rows_by_name(result)[MPJPE]
    assert not row["ok"] and not result["ok"] and "world 10002" in row["note"]
    assert ("impossible" if value == -5.0 else "not a finite number") in row["note"]


@pytest.mark.parametrize("name,value", [(F, 1.2), (F, -0.1), ("genre.mixed.window_accuracy",
                                                               1.5),
                                        ("detection.salsa-test.recall", 1.01)])
def test_impossible_scores_fail(tmp_path, name, value):
    data = run_data()
    base = bench_baseline.make_baseline(load(tmp_path, data))
    bad = json.loads(json.dumps(data))
    bad["worlds"]["10000"][name] = value
    row = rows_by_name(gate.check(load(tmp_path, bad), base))[name]
    assert not row["ok"] and "impossible in world 10000" in row["note"]


def test_impossible_ungated_values_and_nonfinite_gated_means_fail(tmp_path):
    data = run_data()
    base = bench_baseline.make_baseline(load(tmp_path, data))
    bad = json.loads(json.dumps(data))
    bad["worlds"]["10001"]["audio.mixed.librosa.f_measure"] = 1.5
    bad["metrics"][MPJPE] = -math.inf
    result = gate.check(load(tmp_path, bad), base)
    assert all(r["ok"] for r in result["rows"]) and not result["ok"]
    assert result["invalid"] == [f"{MPJPE} (mean): not a finite number (-inf)",
                                 "audio.mixed.librosa.f_measure (world 10001): 1.5 outside "
                                 "[0, 1]"]


def test_update_refuses_nonfinite_gated_values_naming_them(tmp_path):
    bad = run_data()
    bad["worlds"]["10001"][MPJPE] = math.nan
    bad["worlds"]["10002"][F] = math.inf
    with pytest.raises(InputError, match=f"{F} in world 10002: not a finite number "
                                         rf"\(inf\); {MPJPE} in world 10001: not a finite"):
        bench_baseline.make_baseline(load(tmp_path, bad))


def test_a_metric_undefined_in_some_worlds_is_gated_where_defined(tmp_path):
    name = "motion.belly.model_rms_deg"  # no Figure 5 fidelity without 2 repetitions
    data = run_data()
    del data["worlds"]["10001"][name]
    base = bench_baseline.make_baseline(load(tmp_path, data))
    assert base["gates"][name]["worlds"] == ["10000", "10002"]
    assert base["gates"][name]["n"] == 2 and base["gates"][MPJPE]["n"] == 3
    assert gate.check(load(tmp_path, data), base)["ok"]
    appeared = rows_by_name(gate.check(load(tmp_path, run_data()), base))[name]
    assert not appeared["ok"] and appeared["note"].startswith("present in world 10001")
    lost = json.loads(json.dumps(data))
    del lost["worlds"]["10002"][name]
    row = rows_by_name(gate.check(load(tmp_path, lost), base))[name]
    assert not row["ok"] and row["note"] == "missing in world 10002"


def test_paper_world_is_gated_beside_the_family(tmp_path):
    data = run_data(paper=world(0))
    base = bench_baseline.make_baseline(load(tmp_path, data))
    assert base["paper"][MPJPE]["n"] == 1
    assert base["paper"][MPJPE]["mean_threshold"] == pytest.approx(4.2)
    worse = json.loads(json.dumps(data))
    worse["paper"][MPJPE] = 4.5
    result = gate.check(load(tmp_path, worse), base)
    assert [(r["name"], r["block"]) for r in result["rows"] if not r["ok"]] == [(MPJPE,
                                                                                 "paper")]
    assert "(paper)" in gate.format_table(result["rows"])
    missing = json.loads(json.dumps(data))
    del missing["paper"]
    assert not gate.check(load(tmp_path, missing), base)["ok"]
    no_paper = bench_baseline.make_baseline(load(tmp_path, run_data()))
    assert gate.check(load(tmp_path, data), no_paper)["unlisted"]


def test_schema_1_metrics_are_from_an_older_bench(tmp_path):
    old = write(tmp_path / "old.json", {"schema": 1, "preset": "smoke", "seed": 0,
                                        "metrics": {MPJPE: 4.0}})
    with pytest.raises(InputError, match="single-world metrics file .*schema 1.*older bench"
                                         ".*re-run the bench"):
        gate.load_run(old)
    with pytest.raises(InputError, match="metrics file .* not found"):
        gate.load_run(tmp_path / "nope.json")


@pytest.mark.parametrize("data,match", [
    ([], "a baseline is a JSON object"),
    ({"schema": 1, "gates": {}}, "baseline schema 1, this version reads schema 2"),
    ({"schema": 2, "seeds": SEEDS, "gates": {}}, "gates nothing"),
    ({"schema": 2, "seeds": SEEDS, "gates": []}, "'gates' should map"),
    ({"schema": 2, "seeds": SEEDS}, "'gates' should map"),
    ({"schema": 2, "seeds": "10000", "gates": {MPJPE: {}}}, "'seeds' should be"),
    ({"schema": 2, "seeds": SEEDS, "gates": {MPJPE: {"direction": "max"}}}, "direction"),
    ({"schema": 2, "seeds": SEEDS, "gates": {MPJPE: 3}}, "direction"),
])
def test_baselines_of_the_wrong_shape_are_refused(tmp_path, data, match):
    with pytest.raises(InputError, match=match):
        bench_baseline.load_baseline(write(tmp_path / "baseline.json", data))


def test_baseline_with_a_nonfinite_threshold_is_refused(tmp_path):
    base = bench_baseline.make_baseline(load(tmp_path, run_data()))
    base["gates"][MPJPE]["worst_threshold"] = math.inf
    with pytest.raises(InputError, match=f"gate '{MPJPE}' should have"):
        bench_baseline.load_baseline(write(tmp_path / "baseline.json", base))


def test_cli_gate(tmp_path, capsys):
    from dancebench.cli import main

    run = write(tmp_path / "metrics.json", run_data())
    base = tmp_path / "baseline.json"
    assert main(["gate", str(run), "--baseline", str(base), "--update"]) == 0
    assert "gates over 3 worlds\n" in capsys.readouterr().out
    partial = run_data()
    del partial["worlds"]["10001"]["motion.belly.model_rms_deg"]
    write(tmp_path / "partial.json", partial)
    assert main(["gate", str(tmp_path / "partial.json"), "--baseline",
                 str(tmp_path / "partial-baseline.json"), "--update"]) == 0
    assert "defined in fewer worlds: motion.belly.model_rms_deg (2 of 3)" in \
           capsys.readouterr().out
    assert main(["gate", str(run), "--baseline", str(base), "--verbose"]) == 0
    out = capsys.readouterr().out
    n_gates = len(json.loads(base.read_text())["gates"])
    assert f"{n_gates} of {n_gates} gates pass" in out
    assert "ungated audio.mixed.librosa.f_measure: librosa's beat tracker" in out
    write(run, planted(run_data(), "genre.mixed.window_accuracy", 0.5))
    assert main(["gate", str(run), "--baseline", str(base)]) == 1
    out = capsys.readouterr().out
    assert "regressions: genre.mixed.window_accuracy" in out and "FAIL" in out
    assert "ungated (--verbose gives the reasons)" in out
    bad = run_data()
    bad["worlds"]["10000"]["tracking.salsa-test.apf.wobble"] = 1.0
    write(run, bad)
    assert main(["gate", str(run), "--baseline", str(base)]) == 1
    assert "neither gated by the baseline nor listed in UNGATED: tracking.salsa-test.apf." \
           "wobble" in capsys.readouterr().out


@pytest.mark.parametrize("baseline", ['{"schema": 2, "seeds": [10000], "gates": {}}', "[1, 2]",
                                      '{"schema": 2, "seeds": [1], "gates": {"a": [1]}}',
                                      "not json"])
def test_cli_bad_baseline_is_one_line(tmp_path, capsys, baseline):
    from dancebench.cli import main

    run = write(tmp_path / "metrics.json", run_data())
    (tmp_path / "baseline.json").write_text(baseline)
    assert main(["gate", str(run), "--baseline", str(tmp_path / "baseline.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dancebench gate: error: ") and err.count("\n") == 1


WRONG = ["x", None, True, [], {}, [1], {"a": 1}, math.nan, -1]


@pytest.mark.parametrize("key", ["schema", "seeds", "metrics", "worlds", "paper"])
def test_every_top_level_key_of_metrics_of_the_wrong_type_is_refused_or_fails(tmp_path, key):
    base = bench_baseline.make_baseline(load(tmp_path, run_data()))
    for value in WRONG:
        try:
            run = load(tmp_path, dict(run_data(), **{key: value}))
        except InputError:
            continue
        # accepted only where harmless: the gate reads the worlds, not the flat means,
        # and a paper world the baseline does not gate fails as unlisted
        ok = gate.check(run, base)["ok"]
        assert (key, value, ok) in (("metrics", {}, True), ("metrics", {"a": 1}, False),
                                    ("paper", None, True), ("paper", {}, True),
                                    ("paper", {"a": 1}, False))


@pytest.mark.parametrize("field", bench_baseline.GATE_FIELDS)
def test_every_gate_field_of_the_wrong_type_is_refused(tmp_path, field):
    base = bench_baseline.make_baseline(load(tmp_path, run_data()))
    for value in ["x", None, True, [], {}, math.nan, math.inf, -1, 0.5]:
        if value in (-1, 0.5) and field not in ("n", "spread", "margin"):
            continue  # a threshold may be negative or fractional
        if value == 0.5 and field != "n":
            continue
        broken = json.loads(json.dumps(base))
        broken["gates"][MPJPE][field] = value
        with pytest.raises(InputError, match=f"gate '{MPJPE}' should have"):
            bench_baseline.load_baseline(write(tmp_path / "baseline.json", broken))
