"""Table 7.1's comparison: the paired verdict on hand-made runs, and a quick paired campaign of NMPC
against gradient optimal control on ch7-compare that writes the table, the histograms and the verdict."""
from __future__ import annotations

import json

import numpy as np
import pytest

from chase.scenarios.campaigns.store import RunRecord, RunStore
from chase.scenarios.campaigns.table_7_1 import (
    CONTROLLERS,
    THESIS,
    compare_records,
    controller_variants,
    paired_verdict,
    run_comparison,
)
from chase.scenarios.cli.main import main


def records(values: dict[str, list[float]], metric: str = "s_utot") -> list[RunRecord]:
    return [RunRecord(name, i, i, "ok", None, (), {metric: v}, 0.0) for name, xs in values.items()
            for i, v in enumerate(xs)]


def test_a_consistent_paired_difference_names_the_winner(rng):
    base = rng.normal(400.0, 50.0, 30)
    recs = records({"nmpc": list(base), "gradient": list(base - 5.0 + rng.normal(0, 1.0, 30))})
    lower = paired_verdict(recs, "nmpc", "gradient", "s_utot", "lower")
    assert lower["winner"] == "gradient" and lower["n"] == 30
    assert lower["mean_difference"] == pytest.approx(-5.0, abs=1.0)
    assert paired_verdict(recs, "nmpc", "gradient", "s_utot", "higher")["winner"] == "nmpc"


def test_noise_around_zero_names_no_winner(rng):
    base = rng.normal(400.0, 50.0, 30)
    recs = records({"nmpc": list(base), "gradient": list(base + rng.normal(0.0, 1.0, 30))})
    v = paired_verdict(recs, "nmpc", "gradient", "s_utot", "lower")
    assert v["winner"] is None and abs(v["mean_difference"]) < 2 * v["standard_error"]


def test_pairing_uses_only_runs_both_completed():
    nmpc = [10.0 * i for i in range(1, 13)]
    recs = records({"nmpc": nmpc, "gradient": [x - 1.0 for x in nmpc]})
    recs[2] = RunRecord("nmpc", 2, 2, "failed", "boom", (), {}, 0.0)
    v = paired_verdict(recs, "nmpc", "gradient", "s_utot", "lower")
    assert v["n"] == 11 and v["mean_difference"] == pytest.approx(-1.0) and v["standard_error"] == 0.0
    assert v["winner"] == "gradient"  # the same improvement on every shared run
    one_pair = paired_verdict(recs[:1] + recs[12:13], "nmpc", "gradient", "s_utot", "lower")
    assert one_pair["n"] == 1 and one_pair["winner"] is None and one_pair["standard_error"] is None


def test_no_verdict_on_fewer_than_ten_pairs():
    recs = records({"nmpc": [10.0, 20.0, 30.0, 40.0], "gradient": [9.0, 19.0, 29.0, 39.0]})
    v = paired_verdict(recs, "nmpc", "gradient", "s_utot", "lower")
    assert v["n"] == 4 and v["standard_error"] == 0.0 and v["winner"] is None  # a clear difference, too few runs
    text = compare_records(recs, ["nmpc", "gradient"], scenario="x", runs=4).text
    assert "- s_utot (lower is better): no verdict on 4 paired runs (it takes 10)" in text
    row = next(line for line in text.splitlines() if line.startswith("| s_utot"))
    assert row.split(" | ")[-2] == "no verdict (under 10 pairs)"  # the table's "better" column says so too


def test_table_sets_the_thesis_beside_ours_and_says_who_did_better(rng):
    base = rng.normal(400.0, 30.0, 20)
    recs = records({"nmpc": list(base), "gradient": list(base + 8.0 + rng.normal(0, 1.0, 20))})
    c = compare_records(recs, ["nmpc", "gradient"], scenario="ch7-compare", runs=20)
    row = next(line for line in c.text.splitlines() if line.startswith("| s_utot"))
    cells = [x.strip() for x in row.strip("|").split("|")]
    assert cells[3:5] == ["957.2", "800.2"] and cells[5] == "nmpc" and cells[6] == "optimal"
    assert "**nmpc did better**" in c.text and "Overall, nmpc vs gradient" in c.text
    assert c.stats["s_utot"]["nmpc"]["n"] == 20


def test_missions_completed_and_capped_are_counted_and_means_set_over_the_nmpcs():
    def run(name, i, complete, capped, s_utot):
        metrics = {"mission_complete": complete, "duration_capped": capped, "s_utot": s_utot}
        return RunRecord(name, i, i, "ok", None, (), metrics, 0.0)

    recs = [run("nmpc", 0, 1.0, 0.0, 400.0), run("nmpc", 1, 0.0, 1.0, 600.0),
            run("gradient_open_loop", 0, 1.0, 0.0, 300.0), run("gradient_open_loop", 1, 1.0, 0.0, 450.0),
            RunRecord("gradient_open_loop", 2, 2, "failed", "boom", (), {}, 0.0)]
    c = compare_records(recs, ["nmpc", "gradient_open_loop"], scenario="x", runs=3)
    assert c.missions == {"nmpc": {"runs": 2, "completed": 1, "capped": 1},
                          "gradient_open_loop": {"runs": 2, "completed": 2, "capped": 0}}
    assert ("Missions completed (every target neutralised): nmpc 1 of 2, gradient_open_loop 2 of 2; stopped at "
            "the duration cap: nmpc 1, gradient_open_loop 0.") in c.text
    doc = c.as_json()
    assert doc["ratio_to_nmpc"]["gradient_open_loop"]["s_utot"] == pytest.approx(375.0 / 500.0)
    assert doc["ratio_to_nmpc"]["gradient_open_loop"]["mission_complete"] == pytest.approx(1.0 / 0.5)
    assert "nmpc" not in doc["ratio_to_nmpc"] and doc["missions"] == c.missions
    # Over the runs both completed, run 0 only: 400 m against 300 m (not gradient_open_loop's run 1 as well).
    assert doc["completed"]["stats"]["s_utot"]["gradient_open_loop"]["n"] == 1
    assert doc["completed"]["ratio_to_nmpc"]["gradient_open_loop"]["s_utot"] == pytest.approx(300.0 / 400.0)
    assert "1 runs): s_utot nmpc 400 (n = 1), gradient_open_loop 300 (n = 1)" in c.text
    assert compare_records(recs, ["gradient_open_loop", "nmpc"][:1] + ["gradient"], scenario="x",
                           runs=3).ratio_to_nmpc() == {}


def test_controller_names_are_checked():
    assert [n for n, _ in controller_variants(["nmpc", "gradient", "sampling"])] == ["nmpc", "gradient", "sampling"]
    for bad, message in ((["nmpc"], "at least two"), (["nmpc", "mpc"], "unknown controller 'mpc'"),
                         (["nmpc", "nmpc"], "each controller once")):
        with pytest.raises(ValueError, match=message):
            controller_variants(bad)
    assert set(CONTROLLERS) == {"nmpc", "gradient", "gradient_open_loop", "sampling"}
    assert set(THESIS) == {"nmpc", "optimal"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    # Two paired runs of the 90 s quick form (its missions complete); the report's quick form flies four.
    out = tmp_path_factory.mktemp("compare") / "out"
    with pytest.MonkeyPatch.context() as mp:
        lines = []
        mp.setattr("builtins.print", lambda *a, **k: lines.append(" ".join(map(str, a))))
        code = main(["compare", "ch7-compare", "--controllers", "nmpc,gradient", "--runs", "2", "--quick",
                     "--workers", "2", "--out", str(out)])
    assert code == 0
    with RunStore(out / "runs.sqlite") as store:
        comparison = compare_records(list(store.records()), ["nmpc", "gradient"], scenario="ch7-compare", runs=2)
    return out, comparison, "\n".join(lines)


def test_quick_comparison_writes_the_table_histograms_and_verdict(quick):
    out, c, printed = quick
    assert printed.startswith("# ch7-compare: nmpc vs gradient over 2 paired runs") and "## Verdict" in printed
    for name in ("comparison.md", "comparison.json", "summary.json", "runs.csv", "compare_trajectories.png",
                 "fig7_7_s_utot.png",
                 *(f"hist_{m}.png" for m in ("s_utot", "s_qtot", "eps_f", "d_rel", "t_tot", "p_met"))):
        assert (out / name).stat().st_size > 0, name
    text = (out / "comparison.md").read_text()
    assert text == c.text and text.strip() in printed
    for metric in ("s_utot", "s_qtot", "eps_f", "d_rel", "t_tot", "p_met"):
        line = next(x for x in text.splitlines() if x.startswith(f"- {metric} "))
        assert "no verdict on 2 paired runs" in line  # two runs decide nothing
    assert "solve_time_median [ms]" in text
    doc = json.loads((out / "comparison.json").read_text())
    assert doc["controllers"] == ["nmpc", "gradient"] and doc["thesis_row"]["gradient"] == "optimal"
    assert all(c.stats[m][name]["n"] == 2 for m in ("s_utot", "d_rel") for name in ("nmpc", "gradient"))


def test_quick_comparison_runs_are_paired_and_both_fly_the_same_problem(quick):
    _, c, _ = quick
    # The same cost solved to optimality by two solvers: paired paths agree to a few percent.
    a, b = (c.stats["s_utot"][n]["mean"] for n in ("nmpc", "gradient"))
    assert abs(a - b) < 0.05 * a
    assert c.stats["solve_time_median"]["nmpc"]["n"] == 2


@pytest.mark.slow
def test_full_comparison_of_100_runs(tmp_path):
    c = run_comparison("ch7-compare", ["nmpc", "gradient"], tmp_path, runs=100, workers=2, progress=False)
    assert all(c.stats["s_utot"][n]["n"] >= 95 for n in ("nmpc", "gradient"))
    assert np.isfinite(c.stats["p_met"]["nmpc"]["mean"])


def test_mission_compare_mistakes_exit_2_with_one_line(tmp_path, capsys):
    for args, message in ((["--controllers", "nmpc,mpc"], "unknown controller 'mpc'"),
                          (["--controllers", "nmpc,gradient", "--runs", "0"], "--runs: must be >= 1, got 0"),
                          (["--controllers", "nmpc,gradient", "--set", "uav.controller.N=0"],
                           "uav.controller.N: must be an integer >= 1, got 0")):
        assert main(["compare", "ch7-compare", *args, "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err
    assert not (tmp_path / "out").exists()
