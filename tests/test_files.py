import pytest

from dancebench.errors import InputError
from dancebench.files import atomic_write, read_json, read_toml, sha256_file


def test_atomic_write_text_bytes_and_callable(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write(p, "hello")
    assert p.read_text() == "hello"
    atomic_write(p, b"\x00\x01")
    assert p.read_bytes() == b"\x00\x01"
    atomic_write(p, lambda tmp: tmp.write_bytes(b"xyz"))
    assert sha256_file(p) == "3608bca1e44ea6c4d268eb6db02260269892c0b42b86bbf1e77a6fa16c3c9282"


def test_failed_write_keeps_the_old_file(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")

    def broken(tmp):
        tmp.write_bytes(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(p, broken)
    assert p.read_text() == "old" and [q.name for q in tmp_path.iterdir()] == ["a.txt"]


def test_read_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="nope.json: baseline not found"):
        read_json(tmp_path / "nope.json", "baseline")
    bad = tmp_path / "bad.toml"
    bad.write_text("x = [")
    with pytest.raises(InputError, match="bad.toml: not valid TOML .*; expected a config"):
        read_toml(bad, "config")
