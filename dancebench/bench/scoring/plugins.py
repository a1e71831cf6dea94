"""What the plugin stage left for one world: each plugin's results and errors per recording."""

from __future__ import annotations

import json
from pathlib import Path

from dancebench.bench.report import Table


def read_outcomes(entry):
    """``{subject: outcome dict}`` of a plugin's cache entry (its ``outcomes.json``)."""
    return json.loads((Path(entry) / "outcomes.json").read_text())


def plugin_outcomes(plugins, stage):
    """``{name: (entry, {subject: outcome dict})}`` of the world's plugins of ``stage``."""
    return {name: (Path(entry), read_outcomes(entry))
            for name, (st, entry) in (plugins or {}).items() if st == stage}


def plugin_error_table(outcomes):
    """The failed (plugin, recording) pairs with their errors, or None when none failed."""
    rows = [[name, subject, o["error"]] for name, (_, done) in outcomes.items()
            for subject, o in done.items() if not o["ok"]]
    if not rows:
        return None
    return Table(["plugin", "recording", "error"], rows,
                 "plugins that failed (their other results and every other plugin's are kept)")
