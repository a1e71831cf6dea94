"""Small file helpers shared by every stage: atomic writes, hashes, checked JSON/TOML reads.

- :func:`atomic_write` -- write a file aside and rename it into place, so a reader never
  sees half a file and a failure leaves the old one (or none).
- :func:`sha256_file` -- hex digest of a file's bytes.
- :func:`read_json`, :func:`read_toml` -- parse a file, or raise one
  :class:`~dancebench.errors.InputError` naming the file and what it should have been.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import tomllib
from pathlib import Path

from dancebench.errors import InputError


def atomic_write(path, data):
    """Write ``data`` to ``path`` atomically.

    Parameters
    ----------
    path : path-like
    data : str, bytes or callable
        Text, bytes, or a function called with a temporary path (same folder, same
        suffix, so ``np.save`` or ``savefig`` keep their format) to write into.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    tmp = Path(tmp)
    try:
        if callable(data):
            data(tmp)
        else:
            tmp.write_bytes(data.encode() if isinstance(data, str) else data)
        os.chmod(tmp, 0o644)  # mkstemp makes the file private to its owner
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def sha256_file(path, *, chunk=1 << 20):
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def read_json(path, what="file"):
    """Parse a JSON file.

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, for the error message (``"body file"``, ``"baseline"``).

    Raises
    ------
    InputError
        The file is missing or is not JSON.
    """
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: not valid JSON ({err}); expected a {what}") from None


def read_toml(path, what="file"):
    """Parse a TOML file; errors as :func:`read_json`."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: not valid TOML ({err}); expected a {what}") from None
