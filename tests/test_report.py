import json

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
    assert "| salsa-test | 8.123 |" in md and "![curve](curve.png)" in md
    html = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64," in html and "<td>8.123</td>" in html
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["metrics"] == {"tracking.salsa-test.apf.mpjpe_mm": 8.12345}
    assert metrics["seed"] == 3 and env["versions"]["numpy"] == np.__version__


def test_stage_monitor_sees_allocation():
    with StageMonitor(interval_s=0.01) as m:
        block = np.ones(50 * 2**20 // 8)
        block.sum()
    assert m.wall_s > 0 and m.peak_mb > 50
