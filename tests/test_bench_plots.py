import numpy as np

from dancebench.bench import plots


def _is_png(path):
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plots_write_pngs(tmp_path):
    t = np.linspace(0, 10, 50)
    tempo = np.column_stack([t, 120 + 10 * np.sin(t)])
    assert _is_png(plots.tempo_curves(tmp_path / "t.png", truth=tempo, estimate=tempo[::3]))
    assert _is_png(plots.genre_timeline(tmp_path / "g.png", truth=[(0, 5, "salsa"),
                                        (5, 10, "belly")], windows=[(0, 6, "salsa"),
                                        (6, 10, "belly")]))
    err = {"torso": np.ones(30), "upper": np.zeros(30)}
    assert _is_png(plots.tracking_error(tmp_path / "e.png", fps=30, group_error_deg=err,
                                        mpjpe_mm=np.full(30, 5.0)))
