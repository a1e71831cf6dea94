import json
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dancebench.bench.report import Section, StageMonitor, Table, environment, write_report  # noqa: E402


def test_report_files_carry_tables_figures_and_metrics(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(tmp_path / "curve.png")
    plt.close(fig)
    sections = [Section("Tracking", "APF on six cameras.",
                        [Table(["take", "MPJPE (mm)"], [["salsa-test", 8.12345]])],
                        ["curve.png"])]
    env = environment(seed=3, config_hash="abc")
    write_report(tmp_path, sections, {"tracking.salsa-test.apf.mpjpe_mm": 8.12345},
                 title="t", preset="smoke", seed=3, env=env)
    md = (tmp_path / "report.md").read_text()
    assert "| salsa-test | 8.1 |" in md and "![curve](curve.png)" in md  # mm: 1 decimal
    html = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64," in html and "<td>8.1</td>" in html
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["metrics"] == {"tracking.salsa-test.apf.mpjpe_mm": 8.12345}
    assert metrics["seed"] == 3 and env["versions"]["numpy"] == np.__version__


def test_stage_monitor_sees_allocation():
    with StageMonitor(interval_s=0.01) as m:
        block = np.ones(50 * 2**20 // 8)
        block.sum()
    assert m.wall_s > 0 and m.peak_mb > 50


def test_stage_monitor_counts_cpu_time_of_children():
    import subprocess
    import sys

    with StageMonitor(interval_s=0.02) as m:
        subprocess.run([sys.executable, "-c", "import time\nt = time.process_time()\n"
                        "while time.process_time() - t < 0.5: pass\ntime.sleep(0.1)"],
                       check=True)
    assert m.cpu_s >= 0.3  # the child's busy loop, sampled while it ran


def _worlds():
    from dancebench.bench.pipeline import World

    def sections(v):
        return [Section("Tracking", "APF.", [Table(["take", "MPJPE (mm)"], [["salsa-test", v]])])]

    values = {"10000": 8.0, "10001": 12.0, "10002": 10.0, "paper": 3.0}
    out = {}
    for label, v in values.items():
        seed = 10000 if label == "paper" else int(label)
        card = "paper" if label == "paper" else "family"
        metrics = {"tracking.salsa-test.apf.mpjpe_mm": v, "audio.mixed.f_measure": v / 20}
        if label == "10001":
            metrics["motion.salsa.model_rms_deg"] = float("nan")  # a world without it
        out[label] = (World(seed, card, label), metrics, sections(v))
    return out


def test_bench_metrics_schema_2_means_over_the_family():
    from dancebench.bench.report import bench_metrics

    worlds = {w: m for w, (_, m, _) in _worlds().items()}
    doc = bench_metrics(worlds, preset="smoke", card="family", config="reference")
    assert list(doc) == ["schema", "preset", "card", "config", "seeds", "metrics", "worlds",
                         "paper"]
    assert doc["schema"] == 2 and doc["seeds"] == [10000, 10001, 10002]
    assert doc["metrics"]["tracking.salsa-test.apf.mpjpe_mm"] == 10.0  # paper not in the mean
    assert math.isnan(doc["metrics"]["motion.salsa.model_rms_deg"])
    assert list(doc["worlds"]) == ["10000", "10001", "10002"]
    assert doc["paper"]["tracking.salsa-test.apf.mpjpe_mm"] == 3.0
    del worlds["paper"]
    assert "paper" not in bench_metrics(worlds, preset="smoke", card="family", config="r")


def test_bench_report_gives_distributions_beside_the_paper_card(tmp_path):
    from dancebench.bench.report import write_bench_report

    write_bench_report(tmp_path, _worlds(), preset="smoke", card="family", config="reference",
                       env={"wall_s_total": 1.0})
    md = (tmp_path / "report.md").read_text()
    assert md.startswith("# dancebench smoke: 3 worlds of the family card (seeds 10000-10002, "
                         "report seeds)")
    # metric, worlds, mean [interval], p5 from the worse end (the 95th), worst, best, paper
    assert "| tracking.salsa-test.apf.mpjpe_mm | 3 | 10.0 [5.0, 15.0] | 11.8 | 12.0 | 8.0 | " \
        "3.0 |" in md
    assert "| audio.mixed.f_measure | 3 | 0.500 [0.252, 0.748] | 0.410 | 0.400 | 0.600 | " \
        "0.150 |" in md
    assert "| motion.salsa.model_rms_deg | 0 | n/a |" in md
    # three stages' distributions, four worlds and the environment are folded
    assert md.count("<details>") == 8 and "## World paper (the paper card)" in md
    for label in ("10000", "10001", "10002", "paper"):
        assert (tmp_path / "worlds" / label / "report.html").exists()
    html = (tmp_path / "report.html").read_text()
    assert "<details>" in html and "<td>11.8</td>" in html and "<pre>" not in html
    assert json.loads((tmp_path / "metrics.json").read_text())["card"] == "family"


def test_bench_report_on_development_seeds_says_so(tmp_path):
    from dancebench.bench.report import write_bench_report

    worlds = {k: v for k, v in _worlds().items() if k == "10000"}
    write_bench_report(tmp_path, worlds, preset="smoke", card="family", config="r", env={},
                       dev=True)
    assert "(seed 10000, development seeds, not a report)" in (tmp_path / "report.md").read_text()


def test_bench_report_links_each_world_report(tmp_path):
    from dancebench.bench.report import write_bench_report

    write_bench_report(tmp_path, _worlds(), preset="smoke", card="family", config="r", env={})
    md = (tmp_path / "report.md").read_text()
    assert "[worlds/10001/report.html](worlds/10001/report.html)" in md
    assert "<a href='worlds/paper/report.html'>" in (tmp_path / "report.html").read_text()
