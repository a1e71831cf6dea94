"""Where plugins come from: the shipped peers, Python entry points and config commands.

Three sources, looked up in this order, the first of a name winning:

1. **Shipped peers** (:data:`SHIPPED`): the field's libraries beside ours, each run only
   when its library imports (``pip install 'dancebench[peers]'``): librosa's and
   essentia's beat trackers, aniposelib's triangulation.
2. **Entry points** of installed packages, in the groups of
   :data:`dancebench.plugins.base.STAGES` (``dancebench.trackers``,
   ``dancebench.beat_trackers``, ``dancebench.genre_classifiers``,
   ``dancebench.dance_models``); each names a class of the stage's interface
   (:mod:`dancebench.plugins.base`), built without arguments.
3. **Command templates** of a bench config, for a plugin in any language::

       [capture.plugins.mytracker]        # a tracker
       command = "mytracker {take} {out}"  # also {detections}: the system's markers2d.npz
       timeout_s = 600

       [audio.plugins.mybeats]            # a beat tracker
       command = "mybeats {audio} {out}"   # writes OUT/beats.txt (and OUT/tempo.txt)

   A template is split like a shell line (:func:`shlex.split`) and run without a shell.

:class:`PluginSpec` describes one plugin without importing it; :func:`discover` lists
them, :func:`find` returns one by name and :func:`instantiate` builds a Python plugin.
A plugin that is not known, an entry point that fails to import and a class of the
wrong interface each raise :class:`~dancebench.plugins.base.PluginError` naming it.
"""

from __future__ import annotations

import importlib
import shlex
from dataclasses import dataclass
from importlib import metadata

from dancebench.errors import InputError
from dancebench.files import short_repr
from dancebench.plugins.base import INTERFACES, STAGES, PluginError

#: The peers dancebench ships: ``{stage: {name: "module:Class"}}``.
SHIPPED = {
    "tracker": {"aniposelib": "dancebench.plugins.anipose:AniposeDLT",
                "aniposelib-ransac": "dancebench.plugins.anipose:AniposeRansac"},
    "beat_tracker": {"librosa": "dancebench.plugins.beats:LibrosaBeats",
                     "essentia": "dancebench.plugins.beats:EssentiaBeats"},
}
#: Bench config tables whose ``plugins`` sub-tables hold command templates, and the stage.
COMMAND_TABLES = {"capture": "tracker", "audio": "beat_tracker"}
#: Placeholders a command template of each stage may use.
PLACEHOLDERS = {"tracker": ("take", "out", "detections"), "beat_tracker": ("audio", "out")}
DEFAULT_TIMEOUT_S = 600.0


@dataclass(frozen=True)
class PluginSpec:
    """One plugin, described without importing it.

    Attributes
    ----------
    name : str
    stage : str
        A key of :data:`~dancebench.plugins.base.STAGES`.
    source : str
        ``"shipped"``, ``"entry point (DIST VERSION)"`` or ``"command"``.
    target : str
        ``"module:Class"`` of a Python plugin, the template of a command plugin.
    timeout_s : float
        Wall-clock limit of one run of the plugin's process.
    """

    name: str
    stage: str
    source: str
    target: str
    timeout_s: float = DEFAULT_TIMEOUT_S

    @property
    def is_command(self):
        """True for a command-template plugin."""
        return self.source == "command"

    def to_dict(self):
        """Plain data (what a cache key of the plugin's outputs covers)."""
        return {"name": self.name, "stage": self.stage, "source": self.source,
                "target": self.target, "timeout_s": self.timeout_s}


def command_specs(tables, *, source="config"):
    """Command-template plugins of a bench config's ``[capture]`` and ``[audio]`` tables.

    Parameters
    ----------
    tables : dict
        ``{"capture": {...}, "audio": {...}}``: each table's ``plugins`` sub-table.
    source : str
        The file, for error messages.

    Returns
    -------
    list of PluginSpec
    """
    specs = []
    for table, stage in COMMAND_TABLES.items():
        for name, entry in (tables.get(table) or {}).items():
            where = f"{source} [{table}.plugins.{name}]"
            if not isinstance(entry, dict) or set(entry) - {"command", "timeout_s"}:
                raise InputError(f"{where}: expected a table with command (and timeout_s), "
                                 f"got {short_repr(entry)}")
            command = entry.get("command")
            if not isinstance(command, str) or not command.strip():
                raise InputError(f"{where}: command = {short_repr(command)}, expected a "
                                 "non-empty string such as \"mytracker {take} {out}\"")
            _check_template(where, command, PLACEHOLDERS[stage])
            timeout = entry.get("timeout_s", DEFAULT_TIMEOUT_S)
            if isinstance(timeout, bool) or not isinstance(timeout, int | float) \
                    or not 0 < timeout < 1e6:
                raise InputError(f"{where}: timeout_s = {short_repr(timeout)}, expected "
                                 "seconds > 0")
            specs.append(PluginSpec(name, stage, "command", command, float(timeout)))
    return specs


def _check_template(where, command, allowed):
    """Refuse a template that does not split or names an unknown placeholder."""
    import string

    try:
        words = shlex.split(command)
        fields = {f for w in words for _, f, _, _ in string.Formatter().parse(w) if f}
    except ValueError as err:
        raise InputError(f"{where}: command {command!r} does not parse ({err})") from None
    unknown = sorted(fields - set(allowed))
    if unknown:
        raise InputError(f"{where}: command {command!r} uses {unknown}; known "
                         f"placeholders: {', '.join('{' + a + '}' for a in allowed)}")


def _entry_points(stage):
    """Entry points of ``stage``'s group as specs (their distribution named)."""
    out = []
    for ep in metadata.entry_points(group=STAGES[stage]):
        dist = f"{ep.dist.name} {ep.dist.version}" if ep.dist is not None else "unknown"
        out.append(PluginSpec(ep.name, stage, f"entry point ({dist})", ep.value))
    return out


def discover(stage=None, *, commands=()):
    """Every known plugin, shipped first, then entry points, then ``commands``.

    Parameters
    ----------
    stage : str, optional
        Only this stage's plugins.
    commands : sequence of PluginSpec
        Command-template plugins (:func:`command_specs`).

    Returns
    -------
    list of PluginSpec
        One per (stage, name); an entry point or command may not reuse a shipped name.
    """
    if stage is not None and stage not in STAGES:
        raise InputError(f"plugin stage {stage!r}: expected one of {sorted(STAGES)}")
    stages = [stage] if stage else list(STAGES)
    found = {}
    for s in stages:
        specs = [PluginSpec(n, s, "shipped", t) for n, t in SHIPPED.get(s, {}).items()]
        specs += _entry_points(s) + [c for c in commands if c.stage == s]
        for spec in specs:
            found.setdefault((s, spec.name), spec)
    return list(found.values())


def find(name, stage=None, *, commands=()):
    """The plugin called ``name`` (of ``stage`` if given); a PluginError if none is."""
    matches = [s for s in discover(stage, commands=commands) if s.name == name]
    if not matches:
        known = sorted({s.name for s in discover(stage, commands=commands)})
        raise PluginError(name, f"not installed: no shipped peer, entry point"
                                f"{'' if stage is None else ' of ' + STAGES[stage]} or "
                                f"config command has this name; known: {', '.join(known)}")
    return matches[0]


def instantiate(spec):
    """Import and build a Python plugin; import failures name the plugin."""
    module, _, attr = spec.target.partition(":")
    try:
        cls = getattr(importlib.import_module(module), attr)
        plugin = cls()
    except Exception as err:  # any failure of foreign code is the plugin's
        raise PluginError(spec.name, f"entry point {spec.target!r} failed to load: "
                                     f"{type(err).__name__}: {err}") from None
    if not isinstance(plugin, INTERFACES[spec.stage]):
        raise PluginError(spec.name, f"{spec.target} is a {type(plugin).__name__}, expected a "
                                     f"subclass of dancebench.plugins."
                                     f"{INTERFACES[spec.stage].__name__}")
    plugin.name = spec.name
    return plugin


def availability(spec):
    """Whether ``spec`` can run here and runs in every bench: ``(ok, why, in_bench)``."""
    if spec.is_command:
        import shutil

        exe = shlex.split(spec.target)[0]
        found = shutil.which(exe) is not None
        return found, "" if found else f"command {exe!r} not found", True
    try:
        plugin = instantiate(spec)
    except PluginError as err:
        return False, str(err), True
    ok, why = plugin.available()
    return ok, why, bool(plugin.in_bench)
