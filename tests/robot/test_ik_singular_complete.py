"""Completeness of the complete IK at the wrist and shoulder singularities (issue 17).

Near q6 = 0 (q2 = 0) axes 5 and 7 (1 and 3) are almost collinear. The roots there sit at the vertex of
a ridge of the wrist-alignment residual a few milliradians wide, between the grid's nodes; the
configurations below were missed by the search before the ridge's vertex was located by golden
section (``_search.ridge_seeds``). At exactly q6 = 0 the solutions form a continuum: ik returns a
representative of it, flagged near-singular.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lattebot.robot import _pack, _search, yumi
from lattebot.robot.geometry import wrap_to_pi

#: BASE_MISSES: configurations (model, arm, q) that commit e42616d missed: the first found by the
#: property test below with 600 examples, the others 21 of 4000 drawn within 0.01 rad of q6 = 0 as
#: benchmarks/bench_ik.py draws them.
#: INTERVAL_RULE: ones a first version of the golden-section ridge search missed, because it searched
#: only about nodes whose neighbours were both off SP4's fold.
BASE_MISSES = [
    ("abb", "left", [0.0, -1.625, 1.5625, 0.0,
                     1.0, 0.0078125, 0.0]),
    ("abb", "right", [1.4298783204837338, -1.6150941404411914, 1.5467721543767836, -1.5706056014748757,
                      0.6891478987248547, -0.008293650847835975, -2.2068395771960883]),
    ("abb", "right", [1.0731535512408876, 0.46231718107522246, 1.8637008456245243, -1.2401381956100797,
                      4.65066297082607, 0.007086328641390886, 3.360152134345265]),
    ("abb", "right", [-1.3780354576973142, -1.0690337717083085, 1.5124456245523423, -0.6362515663163102,
                      2.56358053226041, -0.00804772433283001, 0.940878948581239]),
    ("abb", "left", [0.4233732883872827, -1.6423867275728243, -1.6393057856309614, 0.8207970058653467,
                     -2.09130443897733, -0.008059900776751113, 1.9301375850133216]),
    ("abb", "left", [-1.3650948756319383, -1.3775456919368807, 1.6045268713666503, -1.1186888592036062,
                     -4.743574759631352, 0.005794321613433512, -2.1217986136225164]),
    ("urdf", "right", [-2.4007396521006226, -1.3826688308207604, -1.7390095634322336, -1.4162141986028596,
                       0.8825637893209608, 0.004856270573823016, 1.7279441729622746]),
    ("urdf", "right", [-1.4336495459142546, -1.2578665665164928, -1.8062822138340975, -1.4256298951029516,
                       4.611637659908221, 0.005398243954837361, -1.3562291356748064]),
    ("urdf", "right", [-1.8412719948072478, -1.8896398858577377, -1.606195023795611, 0.3487852147193715,
                       4.449382116446848, 0.0044892024649984125, -1.406127808353233]),
    ("urdf", "right", [-0.33356854492672694, 0.7445923208528615, 0.11601861926964396, -1.073292603826158,
                       0.17228825079047994, 0.002369651267533482, 0.20378668369701458]),
    ("urdf", "right", [0.6848127426067623, -0.49164879219734337, 1.6021055855171018, -1.158224442815332,
                       2.034511939332769, 0.002744113786962982, -0.6239359936526641]),
    ("urdf", "right", [-1.5341747719612646, 0.745762045296329, -1.741394438907802, -1.1774282428520575,
                       -2.6873502110264473, 0.005019021757970999, -3.5417097509621964]),
    ("urdf", "right", [-0.4448666737383413, 0.3566414927421042, -0.9459115824878108, -1.2019605208593365,
                       2.2889195129980937, 0.008008340616390273, -3.635929290050348]),
    ("urdf", "right", [-1.9581251906338282, -2.2237589114562057, 1.5030819982123043, -0.8663361027199661,
                       2.629273724359922, -0.008408779513049006, 3.7090103216163053]),
    ("urdf", "right", [-2.4563717918159433, -1.3268745425130044, -1.5848986146261095, 0.08341404024522392,
                       4.736862917953796, 0.006307333838165329, 0.4652371426938764]),
    ("urdf", "left", [0.8658794232743872, -1.3183777511836285, 1.627170750872803, -1.1859107857661422,
                      1.865392930902658, 0.009241270050184014, 2.1544205337435827]),
    ("urdf", "left", [1.3258462977373955, -0.7006014654129036, 1.427791027181558, -1.3337170997481698,
                      -1.9144998313927721, 0.00544522244650256, -2.4925750706608794]),
    ("urdf", "left", [0.04452832610265123, -2.329830240860949, -1.5040616880114421, -0.4866822076382211,
                      4.80146640793004, 0.007490326834341534, 0.9071558432510587]),
    ("urdf", "left", [-0.8191099509392008, -1.1877477026565373, 1.7406503272178644, -1.211840019309655,
                      -0.8020584251201637, 0.0074514250387133895, -1.5311574713248306]),
    ("urdf", "left", [-2.456835450197804, -1.9310220315733186, -1.6562065303646751, 0.5852566966016393,
                      4.8043363485116695, 0.002500318643578586, 2.59679704621563]),
    ("urdf", "left", [-0.2978976838608589, -1.790198779534967, 1.49899594527067, -0.06504373650439765,
                      -4.09156731251856, -0.006776835435276542, -0.14057024372404037]),
    ("urdf", "left", [0.07950803900199066, -2.2873868437356166, 1.79712036796963, -1.1888654711244935,
                      -4.923980230034067, 0.005893997436032557, -3.862690523345316]),
]
INTERVAL_RULE = [
    ("abb", "right", [1.102795284934817, -1.6277049768371488, -1.4443671533270357, -1.140126010875278,
                      -2.0876079866373973, 0.0045368834358941994, -1.1585469810710087]),
    ("abb", "left", [-0.8890072508190348, -0.8366456050422875, -1.3911575251824957, -1.4026543043899045,
                     -4.082874498041814, 0.008535293339001408, 0.7927528051590231]),
    ("abb", "left", [1.2477715881078333, -1.5543602177649691, 1.5027410288244556, -0.9054347688204327,
                     0.9122778356463819, 0.005678010136323601, 3.358423987666627]),
    ("urdf", "right", [-2.0247638325013515, 0.5242115350662462, 1.307118750520328, -1.1081702127740602,
                       4.593345688763045, 0.0036553946955626034, 0.0331306020252482]),
    ("urdf", "right", [1.450526717690821, -1.0059046850799052, 1.739951102737201, -1.1596124035229676,
                       -1.4140610842276518, 0.003901196553834571, -3.230390721393628]),
    ("urdf", "left", [2.227597648163034, -1.2734405519017336, -1.706347205707577, 0.9190049061668355,
                      -4.233270565357427, 0.008060220669040415, 1.9529884458630047]),
]


def _found(Q: np.ndarray, q: np.ndarray) -> bool:
    return len(Q) > 0 and bool((np.abs(wrap_to_pi(Q - q)).max(axis=1) < 1e-6).any())


def _sigma(arm, q: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    """Smallest singular value of the 7x7 augmented Jacobian at q (the ik's near-singularity measure)."""
    pose = np.empty(_pack.POSE_SIZE)
    _pack.prepare_pose(arm._pack, arm.fk(q), float(arm.sew_angle(q)), pose)
    return float(_search._sigmas(arm._pack, pose, q[None])[0][0])


@pytest.mark.parametrize(("model", "side", "q"), BASE_MISSES + INTERVAL_RULE)
def test_configurations_missed_before_are_found(model: str, side: str, q: list[float]) -> None:
    arm = yumi.arm(side, model=model)
    q = np.array(q)
    assert _found(arm.ik(arm.fk(q), float(arm.sew_angle(q))), q)


def _near_zero(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.one_of(st.floats(lo, hi), st.floats(-hi, -lo))


@pytest.mark.parametrize("joint", [1, 5])
@settings(max_examples=40, deadline=None, derandomize=True)
@given(data=st.data())
def test_every_configuration_near_a_singularity_is_found(joint: int, data: st.DataObject) -> None:
    """Configurations within 0.01 rad of q2 = 0 or q6 = 0 (but not on it) are found again.

    The one exception allowed: a configuration that is singular to rounding (sigma_min below the
    search's continuum bound) is one point of a numerical continuum; then a returned solution flagged
    near-singular must lie on it within 0.01 rad."""
    side = data.draw(st.sampled_from(["left", "right"]))
    model = data.draw(st.sampled_from(["abb", "urdf"]))
    arm = yumi.arm(side, model=model)
    q = np.array(data.draw(st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(arm.lower, arm.upper)])))
    q[joint] = data.draw(_near_zero(1e-3, 1e-2))
    other = 6 - joint  # keep the other singular joint off its singularity
    if abs(q[other]) < 1e-2:
        q[other] = 0.5
    sols = arm.ik_solutions(arm.fk(q), float(arm.sew_angle(q)))
    if _found(sols.q, q):
        return
    assert _sigma(arm, q) < _search.CONTINUUM_SIGMA, q.tolist()
    close = np.abs(wrap_to_pi(sols.q - q)).max(axis=1) < 1e-2
    assert np.any(close & sols.near_singular), q.tolist()


@pytest.mark.parametrize("side", ["left", "right"])
def test_at_exactly_q6_zero_a_flagged_representative_of_the_continuum_is_returned(side: str) -> None:
    """With axes 5 and 7 collinear only q5 + s q7 (s = +-1 as the axes point) is fixed: ik returns a
    solution equal to q in every other joint and in q5 + s q7, flagged near-singular."""
    arm = yumi.arm(side)
    H = arm._pack[0:21].reshape(7, 3)
    s = 1.0 if H[4] @ H[6] > 0 else -1.0
    rng = np.random.default_rng(23)
    for _ in range(5):
        q = rng.uniform(arm.lower * 0.8, arm.upper * 0.8)
        q[5] = 0.0
        if abs(q[1]) < 0.05:
            q[1] = 0.5
        sols = arm.ik_solutions(arm.fk(q), float(arm.sew_angle(q)))
        other = [0, 1, 2, 3, 5]
        same = (np.abs(wrap_to_pi(sols.q[:, other] - q[other])).max(axis=1) < 1e-6) & (
            np.abs(wrap_to_pi(sols.q[:, 4] + s * sols.q[:, 6] - (q[4] + s * q[6]))) < 1e-6)
        assert np.any(same & sols.near_singular), q.tolist()
