"""The thickness as a choice among candidates (``topology.thickness``): which result is kept
and the table it records, on stand-in results (no solve)."""
from types import SimpleNamespace

from robecolo_nlp.topology.thickness import choose


def _result(zz1_part, satisfied=True, part_satisfied=True, status="Solve_Succeeded"):
    return SimpleNamespace(
        zz1R_kgm2=zz1_part + 0.1, solver={"status": status},
        verification={"satisfied": satisfied},
        extra={"part": {"zz1_kgm2": zz1_part, "zz1R_kgm2": zz1_part + 0.11,
                        "satisfied": part_satisfied, "binding": ["vertical"]}})


def test_the_lightest_part_that_meets_every_requirement_is_kept():
    thin, mid, thick = _result(0.0050, part_satisfied=False), _result(0.0061), _result(0.0065)
    kept = choose([(0.035, thin), (0.042, mid), (0.049, thick)])
    assert kept is mid
    table = kept.extra["thickness"]
    assert table["chosen_m"] == 0.042
    assert [r["thickness_m"] for r in table["candidates"]] == [0.035, 0.042, 0.049]
    assert [r["satisfied"] for r in table["candidates"]] == [False, True, True]
    assert table["candidates"][0]["zz1_part_kgm2"] == 0.0050   # lighter, but it misses


def test_a_design_that_fails_its_grid_check_is_not_kept_even_with_a_good_part():
    light, heavy = _result(0.0050, satisfied=False), _result(0.0070)
    assert choose([(0.035, light), (0.049, heavy)]) is heavy


def test_when_none_meets_the_requirements_the_stiffest_is_kept_and_says_so():
    a, b = _result(0.006, part_satisfied=False), _result(0.007, part_satisfied=False)
    kept = choose([(0.049, b), (0.035, a)])
    assert kept is b and kept.extra["thickness"]["chosen_m"] == 0.049
    assert not any(r["satisfied"] for r in kept.extra["thickness"]["candidates"])
