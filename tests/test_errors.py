"""The exception trees pickle (issue 18, requirement 2): a worker's error reaches the user."""

import inspect
import pickle
import re

import pytest

import dancebench.errors
import synth_data.errors
from dancebench.bench.executor import make_executor
from dancebench.errors import UnknownNameError


def _classes(module):
    return [c for _, c in inspect.getmembers(module, inspect.isclass)
            if issubclass(c, BaseException) and c.__module__ == module.__name__]


def _instance(cls):
    if issubclass(cls, (dancebench.errors.UnknownNameError, synth_data.errors.UnknownNameError)):
        return cls("scenario", "nope", ["random", "salsa"])
    return cls("take.json: fps = 0, expected a finite number > 0")


@pytest.mark.parametrize("module", [dancebench.errors, synth_data.errors],
                         ids=lambda m: m.__name__)
def test_the_trees_hold_the_classes_their_docstrings_list(module):
    listed = set(re.findall(r":class:`(\w+)`", module.__doc__))
    assert {c.__name__ for c in _classes(module)} == listed
    assert len(listed) >= 3


@pytest.mark.parametrize("cls", _classes(dancebench.errors) + _classes(synth_data.errors),
                         ids=lambda c: f"{c.__module__}.{c.__name__}")
def test_every_error_class_survives_a_pickle_round_trip(cls):
    err = _instance(cls)
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is cls and str(back) == str(err) and back.args == err.args
    if hasattr(err, "known"):
        assert (back.kind, back.name, back.known) == (err.kind, err.name, err.known)


def _unknown(name):
    raise UnknownNameError("scenario", name, ["random", "salsa"])


def test_a_workers_unknown_name_error_reaches_the_parent_intact():
    with make_executor("local", workers=1, progress=False) as ex:
        with pytest.raises(UnknownNameError, match="unknown scenario 'nope'; known: random, "
                                                   "salsa"):
            ex.map(_unknown, ["nope"], desc="generate")
