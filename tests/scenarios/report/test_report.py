"""``chase report``: the jobs, the document, the HTML, and a small report end to end.

The end-to-end test runs the real command on three scenario files written for it: the demo with a
two-variant campaign, the chapter 7 mission (its campaign goes through ``chase compare``, Table 7.1) and a
file that fails to load; all shortened to a few simulated seconds. ``chase report --quick`` over every
bundled scenario is the slow test.
"""
from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pytest

from chase.scenarios.cli.main import main
from chase.scenarios.config.claims import judge, parse_claims
from chase.scenarios.config.scenario import data_dir
from chase.scenarios.report.build import check_report_out, describe, plan, with_originals
from chase.scenarios.report.document import (
    Entry,
    campaign_block,
    demote,
    judgements,
    metric_rows,
    run_block,
    section_title,
    solver_line,
    verdict_rows,
)
from chase.scenarios.report.html import html_page, inline, markdown_to_html, slug
from chase.scenarios.report.jobs import JobResult, error_line

CAMPAIGN = """
[campaign]
runs = 50
seed = 3
histograms = ["dist_min"]

[campaign.variants]
pn3 = {"uav.controller.gain" = 3.0}
pn5 = {"uav.controller.gain" = 5.0}
"""


CLAIMS = """
[[claim]]
thesis = "Fig. 0.1"
text = "the UAV gets within a kilometre"
metric = "dist_min"
thesis_value = 10.0
reproduced = { below = 1000.0 }
figure = "distance"

[[claim]]
thesis = "Fig. 0.2"
text = "the UAV gets within a millimetre"
metric = "dist_min"
reproduced = { below = 0.001 }
direction = { below = 1e9 }
reason = "a fixed wing cannot hover over its target"

[[claim]]
thesis = "Table 0.3"
text = "every campaign run completes"
metric = "variants.pn3.ok"
file = "summary.json"
reproduced = { at_least = 2 }
"""


def _shortened(name: str, seconds: float, extra: str = "") -> str:
    text = (data_dir() / f"{name}.toml").read_text()
    text = re.sub(r"^duration = .*$", f"duration = {seconds}", text, flags=re.M)
    text = re.sub(r"^quick_duration = .*$", "", text, flags=re.M)
    text = text.split("\n[[claim]]")[0] + "\n"  # the file's own claims (of its full runs) are not this test's
    return text + extra


# --- the pieces -------------------------------------------------------------------------------------------


def test_markdown_subset_renders_and_escapes():
    text = ("# Title <b>\n\nA *word*, **bold**, `x < y` and [a link](b.html).\n\n- one\n  continued\n- two\n\n"
            "| a | b |\n|---|---|\n| 1 \\| 2 | <i> |\n\n![fig](runs/x/trajectories.png)\n\n```\n<raw>\n```\n")
    out = markdown_to_html(text)
    assert '<h1 id="title-b">Title &lt;b&gt;</h1>' in out
    assert "<em>word</em>" in out and "<strong>bold</strong>" in out and "<code>x &lt; y</code>" in out
    assert '<a href="b.html">a link</a>' in out
    assert "<li>one continued</li>" in out and "<li>two</li>" in out
    assert "<td>1 | 2</td>" in out and "<td>&lt;i&gt;</td>" in out
    assert '<img src="runs/x/trajectories.png" alt="fig"' in out
    assert "<pre><code>&lt;raw&gt;</code></pre>" in out
    assert "<b>" not in out and "<i>" not in out


def test_inline_leaves_no_markup_from_text():
    assert "<script>" not in inline("<script>alert(1)</script> u_x * 2")
    assert slug("Thesis 5.6-5.7: Adaptive (Table 5.1)") == "thesis-5-6-5-7-adaptive-table-5-1"


def test_page_is_a_complete_document():
    page = html_page("t", "## A\n\nb\n")
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>") and '<h2 id="a">' in page


@pytest.mark.parametrize("text, line", [
    ("Traceback ...\nchase: error: uav.r_min: must be > 0, got -3\n", "chase: error: uav.r_min: must be > 0, got -3"),
    ("some output\nSegmentation fault\n", "Segmentation fault"),
    ("", "exit status -11"),
])
def test_error_line(text, line):
    assert error_line(text, -11) == line


def test_describe_finds_the_thesis_section_and_the_campaign():
    e = describe("ch7-compare")
    assert (e.section, e.campaign, e.controllers, e.variants) == ("7.6.2", True,
                                                                   ("nmpc", "gradient", "gradient_open_loop"), 3)
    assert describe("ch7-projectile").controllers == ()  # a mission campaign of its own: chase mc
    assert e.quick_duration < e.duration
    assert describe("demo-pursuit").section == ""
    assert describe("no-such-scenario") == Entry("no-such-scenario", "no-such-scenario", "", "")
    assert describe("../elsewhere/mine.toml").name == "mine"
    assert section_title("7.6.2") == "Thesis 7.6.2: NMPC versus optimal control (Table 7.1)"


def test_plan_quick_and_full():
    entries = [describe("ch7-compare"), describe("ch5-adaptive"), describe("demo-pursuit")]
    runs, campaigns = plan(entries, quick=True, runs=4, jobs=2)
    assert [j.argv[:2] for j in runs] == [("run", "ch7-compare"), ("run", "ch5-adaptive"), ("run", "demo-pursuit")]
    assert all(j.argv[-1] == "--quick" for j in runs + campaigns)
    assert [(j.kind, j.name, j.units) for j in campaigns] == [("compare", "ch7-compare", 12),
                                                              ("mc", "ch5-adaptive", 24)]
    assert campaigns[0].argv[2:4] == ("--controllers", "nmpc,gradient,gradient_open_loop")
    runs, campaigns = plan(entries, quick=False, runs=100, jobs=2)
    assert "--quick" not in runs[0].argv and ("--runs", "100") == campaigns[1].argv[2:4]


def test_metric_rows_put_each_uav_in_its_column():
    head, rows = metric_rows({"dist_mean": 3.0, "uav0.dist_mean": 2.0, "uav1.dist_mean": 4.0, "uav1.bank_max": 0.1,
                              "solve_time_median": 0.01, "target0.path_length": 5.0}, ["left", "right"])
    assert head == ["metric", "unit", "all", "left", "right"]
    assert rows == [["dist_mean", "m", 3.0, 2.0, 4.0], ["bank_max", "rad", "", "", 0.1],
                    ["target0.path_length", "m", 5.0, "", ""]]
    assert "2 failed" in solver_line({"solver_solves": 10, "solver_failures": 2, "fallbacks": 1,
                                      "fallback_safe_hold": 1, "solve_time_median": 0.002})


def test_a_failed_thesis_campaign_still_shows_the_thesis_table(tmp_path):
    entry = describe("ch5-adaptive")
    _, (job,) = plan([entry], quick=True, runs=4, jobs=1)
    lines = campaign_block(tmp_path, entry, JobResult(job, False, "chase: error: boom", 1.0, 0.5))
    text = "\n".join(lines)
    assert "**failed**" in text and "`chase: error: boom`" in text
    assert "| original | 10.5 | 0.78 | 150 |" in text and "| adaptive | 8.9 | 0.92 | 175 |" in text


def test_demote_headings():
    assert demote("# A\ntext #1\n## B", 2) == "### A\ntext #1\n#### B"


def test_out_folder_that_is_not_a_report_is_refused(tmp_path):
    (tmp_path / "keep.txt").write_text("mine")
    with pytest.raises(ValueError, match="was not written by chase"):
        check_report_out(tmp_path)


def test_bad_arguments_are_one_line_errors(tmp_path, capsys):
    assert main(["report", "--runs", "0", "--out", str(tmp_path / "r")]) == 2
    assert capsys.readouterr().err.strip() == "chase: error: --runs: must be >= 1, got 0"
    assert not (tmp_path / "r").exists()


# --- end to end -------------------------------------------------------------------------------------------


def _sections(page: str) -> dict[str, str]:
    parts = re.split(r'<h2 id="[^"]*">(.*?)</h2>', page)
    return {html.unescape(title): body for title, body in zip(parts[1::2], parts[2::2])}


@pytest.fixture(scope="module")
def small_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    files = {"demo": _shortened("demo-pursuit", 3.0, CAMPAIGN + CLAIMS),
             "mission": _shortened("ch7-compare", 3.0),
             "broken": _shortened("demo-pursuit", 3.0).replace("r_min = 100.0", "r_min = -3.0")}
    for name, text in files.items():
        (root / f"{name}.toml").write_text(text)
    out = root / "out"
    code = main(["report", "--quick", "--runs", "2", "--jobs", "1", "--out", str(out),
                 "--only", ",".join(str(root / f"{n}.toml") for n in files)])
    return code, out


def test_small_report_completes_with_the_failure_reported(small_report):
    code, out = small_report
    assert code == 1  # one scenario failed; the report is written all the same
    assert sorted(p.name for p in out.iterdir()) == [".chase-manifest.json", "campaigns", "index.html", "logs",
                                                     "report.json", "report.md", "runs"]
    jobs = {(j["kind"], j["name"]): j for j in json.loads((out / "report.json").read_text())["jobs_run"]}
    assert {k: j["ok"] for k, j in jobs.items()} == {("run", "demo"): True, ("run", "mission"): True,
                                                    ("run", "broken"): False, ("mc", "demo"): True,
                                                    ("compare", "mission"): True}
    assert jobs["run", "broken"]["error"] == "chase: error: uav.r_min: must be > 0, got -3.0"
    assert not list(out.parent.glob(".out.*"))  # the temporary folder was renamed
    assert not list(out.glob("campaigns/*/runs.sqlite-*"))  # our looks at the stores left no WAL behind


def test_every_image_exists_and_every_section_has_content(small_report):
    _, out = small_report
    page = (out / "index.html").read_text()
    images = re.findall(r'<img src="([^"]+)"', page)
    assert len(images) >= 8
    assert [src for src in images if not (out / html.unescape(src)).is_file()] == []
    sections = _sections(page)
    assert {"Results", "Table 7.1", "Thesis 7.6.2: NMPC versus optimal control (Table 7.1)", "Other scenarios",
            "Solver statistics", "Deviations from the thesis", "Versions and machine", "Run times"} <= set(sections)
    assert list(sections)[:3] == ["Contents", "Results", "Table 7.1"]  # the report leads with its results
    empty = [title for title, body in sections.items() if len(re.sub(r"<[^>]+>|\s", "", body)) < 40]
    assert not empty


def test_sections_hold_the_tables(small_report):
    _, out = small_report
    sections = _sections((out / "index.html").read_text())
    mission = sections["Table 7.1"]
    assert "957.2" in mission and "800.2" in mission  # Table 7.1's numbers beside ours
    assert "nmpc (ours)" in mission and "gradient (ours)" in mission
    other = sections["Other scenarios"]
    assert "<th>pn3</th>" in other and "<th>pn5</th>" in other and "dist_min" in other
    assert "failed" in other and "uav.r_min: must be &gt; 0, got -3.0" in other
    assert "casadi" in sections["Versions and machine"] and "nproc" in sections["Versions and machine"]
    assert "Bank-angle limit" in sections["Deviations from the thesis"]
    md = (out / "report.md").read_text()
    assert md.count("\n## ") == len(sections) and "![trajectories](runs/demo/trajectories.png)" in md


def test_the_results_table_judges_every_claim_on_the_data(small_report):
    _, out = small_report
    md = (out / "report.md").read_text()
    results = md.split("## Results")[1].split("\n## ")[0]
    rows = [r for r in results.splitlines() if r.startswith("| [demo]")]
    assert len(rows) == 3
    within, hover, campaign = rows
    assert "**reproduced**" in within and "< 1000" in within and "| 10 m |" in within
    assert "**direction only** (a fixed wing cannot hover over its target)" in hover
    assert "**reproduced**" in campaign and ">= 2" in campaign
    assert "claims, 2 reproduced, 1 direction only, 0 not reproduced" in results
    assert "answers thesis Fig. 0.1" in md  # the distance figure's caption
    metrics = md.split("#### Metrics of demo that bear on its claims")[1].split("####")[0]
    assert "dist_min" in metrics and "control_effort" not in metrics  # only what the claims read


def test_a_claim_of_a_failed_run_is_not_comparable(tmp_path):
    claim = Entry("x", "x", "", "", claims=(parse_claims([{"thesis": "Fig. 1", "text": "t", "metric": "dist_min",
                                                           "reproduced": {"below": 1.0}}])))
    (j,) = judgements(tmp_path, claim, None, None)
    assert j.verdict == "not comparable" and j.detail == "the closed loop did not run"


def test_a_ratio_claim_shows_no_unit(tmp_path):
    (claim,) = parse_claims([{"thesis": "Table 7.1", "text": "t", "file": "comparison.json", "thesis_value": 0.836,
                              "metric": "completed.ratio_to_nmpc.gradient_open_loop.s_utot",
                              "reproduced": {"below": 1.0}}])
    entry = Entry("x", "x", "", "", claims=(claim,))
    doc = {"completed": {"ratio_to_nmpc": {"gradient_open_loop": {"s_utot": 1.079}}}}
    (row,) = verdict_rows(entry, [judge(claim, doc)])
    assert row[3:5] == ["0.836", "1.079"]  # a ratio of two path lengths, not metres


def test_a_twin_is_judged_and_shown_beside_its_original(tmp_path):
    twin = describe("ch3-zigzag-jsbsim")
    assert twin.twin_of == "ch3-zigzag" and twin.section == "3.5.3"
    assert [e.name for e in with_originals([twin])] == ["ch3-zigzag-jsbsim", "ch3-zigzag"]
    assert [e.name for e in with_originals([describe("ch3-zigzag"), twin])] == ["ch3-zigzag", "ch3-zigzag-jsbsim"]
    (job, original_job), _ = plan([twin, describe("ch3-zigzag")], quick=True, runs=4, jobs=1)
    for j, metrics in ((job, {"frac_in_range": 0.6, "dist_mean": 470.0, "height_error_max": 9.0}),
                       (original_job, {"frac_in_range": 0.72, "dist_mean": 477.0})):
        (tmp_path / j.out).mkdir(parents=True)
        (tmp_path / j.out / "metrics.json").write_text(json.dumps(metrics))
    run, original = JobResult(job, True, "", 1.0, 1.0), JobResult(original_job, True, "", 1.0, 1.0)
    js = {j.claim.metric: j for j in judgements(tmp_path, twin, run, None, original)}
    assert js["frac_in_range"].value == pytest.approx(0.6 / 0.72) and js["frac_in_range"].verdict == "reproduced"
    assert js["height_error_max"].value == 9.0  # not relative: its own value
    alone = {j.claim.metric: j for j in judgements(tmp_path, twin, run, None)}
    assert alone["frac_in_range"].verdict == "not comparable" and "original" in alone["frac_in_range"].detail
    text = "\n".join(run_block(tmp_path, twin, run, list(js.values()), original))
    assert "#### ch3-zigzag-jsbsim beside ch3-zigzag" in text
    assert "| frac_in_range |  | 0.72 | 0.6 |" in text and "| height_error_max | m | - | 9 |" in text


def test_a_second_report_replaces_the_first(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # relative file names are the caller's, though the jobs run in the report folder
    for name in ("first", "second"):
        Path(f"{name}.toml").write_text(f'name = "{name}"\n')
        assert main(["report", "--quick", "--out", "report", "--only", f"{name}.toml"]) == 1
    jobs = json.loads(Path("report/report.json").read_text())["jobs_run"]
    assert [j["name"] for j in jobs] == ["second"] and "### second" in Path("report/report.md").read_text()
    assert jobs[0]["error"] == "chase: error: description: required key missing"


@pytest.mark.slow
def test_the_quick_report_of_every_scenario(tmp_path):
    out = tmp_path / "report"
    assert main(["report", "--quick", "--out", str(out)]) == 0
    page = (out / "index.html").read_text()
    assert all((out / html.unescape(src)).is_file() for src in re.findall(r'<img src="([^"]+)"', page))
    assert "10.5" in page and "957.2" in page  # Tables 5.1 and 7.1 beside ours
