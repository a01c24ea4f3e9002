"""fk and ik on bad input: one line, exit 2 (issue 18 item 5 and the misleading messages)."""

import json

import pytest
from cli_helpers import assert_clean_refusal, cli, in_tmp  # noqa: F401 (fixtures)

POSE = ["0.3", "-0.2", "0.3"]


@pytest.mark.parametrize("quat, fragment", [
    (["0", "2", "0", "0"], "norm 1"),               # norm 2 was normalised silently
    (["1e300", "1e300", "0", "0"], "norm 1"),       # overflowed to the identity
    (["nan", "0", "0", "1"], "finite"),
    (["0", "0", "0", "0"], "norm 1"),
])
def test_ik_refuses_quaternions_that_are_not_unit(cli, quat, fragment):
    code, out, err = cli(["ik", "--pose", *POSE, *quat])
    assert_clean_refusal(code, err, fragment)
    assert out == ""


def test_ik_normalises_a_rounded_quaternion_and_says_so(cli):
    code, out, err = cli(["ik", "--pose", *POSE, "0", "0.99999", "0", "0", "--psi", "0.5"])
    assert code == 0 and "normalised" in err
    assert json.loads(out)["solutions"]


@pytest.mark.parametrize("psi", ["100", "-3.2", "inf", "nan"])
def test_ik_refuses_an_arm_angle_outside_pi(cli, psi):
    code, _, err = cli(["ik", "--pose", *POSE, "0", "1", "0", "0", "--psi", psi])
    assert_clean_refusal(code, err, "[-pi, pi]")


def test_ik_with_no_solution_says_why(cli):
    code, out, err = cli(["ik", "--pose", "0.3", "-0.2", "0.3", "0", "1", "0", "0", "--psi", "3.1"])
    assert code == 2 and "no solution" in err and json.loads(out)["solutions"] == []


def test_ik_refuses_a_far_position(cli):
    code, _, err = cli(["ik", "--pose", "1e300", "0", "0", "1", "0", "0", "0"])
    assert_clean_refusal(code, err, "within")


@pytest.mark.parametrize("q, fragment", [(["0"] * 6 + ["nan"], "finite"), (["0"] * 6 + ["1e300"], "radians")])
def test_fk_refuses_non_finite_and_absurd_angles(cli, q, fragment):
    code, _, err = cli(["fk", *q])
    assert_clean_refusal(code, err, fragment)


def test_fk_still_answers(cli):
    code, out, _ = cli(["fk", "0", "-1", "0", "-0.5", "0", "0.5", "0"])
    assert code == 0 and len(json.loads(out)["quaternion_wxyz"]) == 4


@pytest.mark.parametrize("argv", [["fk", *["0"] * 6, "9" * 300 + "x"], ["workspace", "--samples", "9" * 300 + ".5"],
                                  ["ik", "--pose", *POSE, "1", "0", "0", "0", "--psi", "9" * 300 + "x"]])
def test_a_300_digit_value_is_not_echoed(cli, in_tmp, argv):
    code, _, err = cli(argv)
    assert code == 2 and "Traceback" not in err
    assert "9" * 40 not in err
