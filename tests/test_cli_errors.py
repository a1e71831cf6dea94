"""Messages, not tracebacks (issue 18, requirements 2 and 7).

A user error is one line naming the option, file or value (exit 2), with the traceback
only under ``--debug``; a bug prints its traceback and asks for a report (exit 70).
Numbers on the command line are checked when parsed, before any work.
"""

import pytest

from dancebench import cli
from dancebench.commands import world
from synth_data.errors import InputError as WorldInputError
from synth_data.scenarios import get_preset


@pytest.mark.parametrize("argv, message", [
    (["generate", "random", "--out", "x", "--workers", "-1"],
     "argument --workers: '-1': expected a whole number >= 1"),
    (["bench", "--preset", "smoke", "--workers", "0"], "--workers: '0': expected a whole"),
    (["bench", "--preset", "smoke", "--seed", "-1"], "--seed: '-1': expected a whole number >= 0"),
    (["bench", "--preset", "smoke", "--worlds", "2.5"], "--worlds: '2.5' is not a whole number"),
    (["compare", "a.toml", "--seeds", "0"], "--seeds: '0': expected a whole number >= 1"),
    (["synthesize", "a.wav", "--model", "m", "--out", "o", "--fps", "nan"],
     "--fps: 'nan': expected a finite number > 0"),
    (["synthesize", "a.wav", "--model", "m", "--out", "o", "--fps", "0"], "--fps: '0'"),
    (["synthesize", "a.wav", "--model", "m", "--out", "o", "--variability", "-1"],
     "--variability: '-1': expected a finite number >= 0"),
    (["synthesize", "a.wav", "--model", "m", "--out", "o", "--azimuth", "inf"],
     "--azimuth: 'inf': expected a finite number"),
    (["train", "--take", "t", "--capture", "c", "--out", "m", "--max-states", "-2"],
     "--max-states: '-2'"),
])
def test_bad_numbers_are_usage_errors_before_any_work(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(argv)
    assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_a_user_error_is_one_line_and_debug_adds_the_traceback(tmp_path, capsys):
    argv = ["capture", str(tmp_path / "nosuch"), "--out", str(tmp_path / "c")]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nosuch: not a take directory" in err
    for where in ([*argv, "--debug"], ["--debug", *argv]):
        assert cli.main(where) == 2
        err = capsys.readouterr().err
        assert "Traceback (most recent call last)" in err and "TakeError" in err
        assert err.splitlines()[-1].startswith("dancebench capture: error: ")


def test_a_bug_prints_its_traceback_and_asks_for_a_report(monkeypatch, capsys):
    def broken(args):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(world, "cmd_check", broken)
    assert cli.main(["check", "."]) == 70
    err = capsys.readouterr().err
    assert "Traceback" in err and "ZeroDivisionError" in err
    assert "this is a bug in dancebench" in err and "please report it" in err


def test_an_os_error_on_a_file_is_one_line_naming_it(monkeypatch, capsys):
    def denied(args):
        raise PermissionError(13, "Permission denied", "/read-only/out")

    monkeypatch.setattr(world, "cmd_check", denied)
    assert cli.main(["check", "."]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "/read-only/out: Permission denied" in err


@pytest.mark.parametrize("key, value", [("duration_s", "inf"), ("duration_s", "nan"),
                                        ("noise_sigma", "inf"), ("fps", "-Infinity")])
def test_world_preset_overrides_must_be_finite(key, value, tmp_path, capsys):
    with pytest.raises(WorldInputError, match="expected finite numbers"):
        get_preset("smoke").replace(**{key: value})
    argv = ["generate", "random", "--preset", "smoke", "--out", str(tmp_path / "t"),
            "--set", f"{key}={value}"]
    assert cli.main(argv) == 2
    assert "expected finite numbers" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()
