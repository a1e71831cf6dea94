import copy

import numpy as np
import pytest

from synth_data.bodies import default_body_spec
from synth_data.errors import InputError
from synth_data.skeleton import GROUPS, Skeleton


@pytest.fixture(scope="module")
def body():
    return Skeleton(default_body_spec(), source="default")


def test_default_body_layout(body):
    assert body.n_dof == 22 and len(body.joint_names) == 15 and len(body.markers) == 15
    assert GROUPS == ("torso", "upper", "lower")
    assert [len(body.group_indices(g)) for g in GROUPS] == [6, 8, 8]
    assert body.dof_names[:3] == ["root_tx", "root_ty", "root_tz"]
    assert body.kinds[0] == "free" and body.parents[0] == -1
    knee = body.joint_index("l_knee")
    assert body.kinds[knee] == "hinge" and np.isclose(np.linalg.norm(body.axes[knee]), 1.0)
    assert body.dof_slices[knee] == slice(body.dof_names.index("l_knee"),
                                          body.dof_names.index("l_knee") + 1)
    rest = body.rest_pose()
    assert rest[2] == pytest.approx(0.98) and not rest[3:].any()
    assert np.array_equal(body.clip(np.full(22, 99.0)), body.upper)
    assert body.to_dict() is body.spec


def _broken(edit):
    spec = copy.deepcopy(default_body_spec())
    edit(spec)
    return spec


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.update(schema=2), "key 'schema' is 2, expected 1"),
    (lambda s: s.pop("joints"), "the spec lacks key 'joints'"),
    (lambda s: s["joints"][1].pop("kind"), "joint 'neck' lacks key 'kind'"),
    (lambda s: s["joints"][1].update(kind="slider"), "key 'kind' is 'slider'"),
    (lambda s: s["joints"][1].update(parent="head"), "key 'parent' is 'head', expected a joint"),
    (lambda s: s["joints"][1].update(offset=[0, 1]), "key 'offset': \\[0, 1\\] is not 3"),
    (lambda s: s["dofs"].pop(), "key 'dofs' lists 21 DoF, the joint kinds need 22"),
    (lambda s: s["dofs"][6].update(group="arms"), "dofs\\[6\\]: key 'group' is 'arms'"),
    (lambda s: s["dofs"][0].update(limits=[1.0, -1.0]), "key 'limits' \\[1.0, -1.0\\] is not"),
    (lambda s: s["dofs"][0].pop("limits"), "dofs\\[0\\] lacks key 'limits'"),
    (lambda s: s["markers"][0].update(joint="tail"), "markers\\[0\\]: key 'joint' is 'tail'"),
    (lambda s: s["markers"][0].update(rgb=[0, 0, 300]), "key 'rgb' \\[0.0, 0.0, 300.0\\]"),
])
def test_bad_specs_name_the_key(edit, message):
    with pytest.raises(InputError, match=f"bad.json: .*{message}"):
        Skeleton(_broken(edit), source="bad.json")


def test_hinge_axis_must_be_unit_and_groups_checked(body):
    spec = _broken(lambda s: s["joints"][body.joint_index("l_knee")].update(axis=[0, 2, 0]))
    with pytest.raises(InputError, match="joint 'l_knee': key 'axis' \\[0.0, 2.0, 0.0\\] is not"):
        Skeleton(spec)
    with pytest.raises(InputError, match="group 'arms' not one of"):
        body.group_indices("arms")
    with pytest.raises(InputError, match="no joint 'tail'; joints: pelvis"):
        body.joint_index("tail")
