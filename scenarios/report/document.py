"""The document of ``chase report``: markdown built from the jobs' output folders.

It leads with the results: one table of every thesis claim (experiment, the claim and the thesis'
number, ours, the verdict computed from the data by the scenario's ``[[claim]]`` rules,
:mod:`chase.scenarios.config.claims`), then Tables 5.1 and 7.1. Then one section per thesis
experiment (scenarios grouped by the section their description names, "Thesis 5.8.2 ..."), each
scenario with its claims and their verdicts, the metrics that bear on them (all of them one click
away in ``metrics.json``), a line of solver statistics in ms and its figures, captioned with the
thesis figure each answers; its Monte Carlo campaign when it has one. Then the solver statistics of
every run, the deviations from the thesis (``docs/deviations.md``), the versions and the machine,
and every job's wall and CPU time. Every path in the document is relative to the report folder.
"""
from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import quote

import tomllib

from chase.scenarios.analysis.metrics import label_unit
from chase.scenarios.campaigns.summary import format_number
from chase.scenarios.campaigns.table_5_1 import THESIS as TABLE_5_1
from chase.scenarios.campaigns.table_7_1 import THESIS as TABLE_7_1
from chase.scenarios.campaigns.task import MAIN_METRICS
from chase.scenarios.config.claims import VERDICTS, Claim, Judgement, judge
from chase.scenarios.report.html import slug
from chase.scenarios.report.jobs import JobResult
from chase.scenarios.report.machine import machine, versions

THESIS_SECTIONS = {
    "3.5.1": "Bank angle and turn rate constraint assessment",
    "3.5.2": "Non-manoeuvring target",
    "3.5.3": "Simple manoeuvring target",
    "3.5.4": "3D evasive target",
    "4.4.1": "Altitude control using the flight-path angle",
    "4.4.2": "Altitude control using the target's image size",
    "4.4.4": "Selected altitude control strategy",
    "5.6-5.7": "Adaptive optimisation and performance evaluation (Table 5.1)",
    "5.8.1": "UAV tracking a target on predefined paths",
    "5.8.2": "UAV tracking an evading aerial target",
    "6.5": "Task assignment (break-away target)",
    "6.6.1": "Multi-UAV tracking of a single target",
    "6.6.2": "Multi-UAV tracking of multiple targets",
    "7.6.1": "Target interception",
    "7.6.2": "NMPC versus optimal control (Table 7.1)",
    "7.6.3": "Projectile deployment",
}
"""Thesis experiment sections and their headings, as the thesis numbers and titles them."""
THESIS_TABLES = {"5.6-5.7": ("Table 5.1", TABLE_5_1), "7.6.2": ("Table 7.1", TABLE_7_1)}
"""The thesis' own numbers, shown when the campaign that reproduces them did not complete."""
FIGURE_ORDER = ("trajectories", "distance", "states", "solve_time")
FIGURE_CAPTIONS = {
    "trajectories": "the paths of the UAVs and targets",
    "distance": "the UAV-target distance over time, with the tracking band",
    "states": "speeds, flight-path angles and commanded accelerations over time",
    "solve_time": "CPU time of every controller solve",
    "ch5_tracking": "tracking distance and the layers' activity (safety, adaptation, wind)",
    "team_trajectories": "the team's and the cluster's paths",
    "velocities": "the UAVs' velocities",
    "accelerations": "the UAVs' commanded and flown accelerations",
    "separations": "UAV-UAV and UAV-target separations against their minima",
    "altitude_band": "the UAVs' altitudes against the band above the cluster",
    "altitude_cost": "each UAV's multi-target altitude cost",
    "projectile": "the net projectile's flights (Fig. 7.8)",
    "manoeuvre": "bank angle and turn rate against their limits (Fig. 3.9)",
    "engagements": "each UAV with its nearest target in 3D",
    "altitude": "flight-path angle, vertical speed and altitude against the desired one (Fig. 4.6)",
    "image_size": "image size, image offset x_c and height above the target (Fig. 4.7)",
    "feasible_sets": "both players' feasible control sets, costs and optima at the start (Figs. 3.3, 3.6)",
    "cluster": "the cluster's hull, centroid and equivalent diameter in plan view (Figs. 6.3, 6.4)",
    "mission_trajectories": "the UAV and the intruders in 3D (Fig. 7.3)",
    "mission_distances": "distances to every intruder, selections and their scores (Figs. 7.4, 7.5)",
    "mission_states": "the UAV's speed against its band and its commands (Fig. 7.4)",
    "path_lengths": "cumulative path lengths of the UAV and the tracked target, and their distance (Fig. 7.5)",
    "compare_trajectories": "each controller on the nominal start: track, distance, |u| (Fig. 7.6)",
    "compare_axes": "each controller's position and acceleration per axis (Fig. 7.6)",
    "fig7_7_s_utot": "the UAV path length per controller over the runs (Fig. 7.7)",
    "fig_5_3_energy": "energy per variant over the runs (Fig. 5.3)",
    "fig_5_4_score": "performance score per variant over the runs (Fig. 5.4)",
    "fig_5_5_area": "area under the distance per variant over the runs (Fig. 5.5)",
    "airframe_acceleration": "the acceleration the planner commanded against what the JSBSim aircraft achieved, along, "
                             "left of and up from its track, with the RMS errors",
    "airframe_states": "the aircraft's bank against its command, pitch, throttle, and height against the autopilot's "
                       "reference",
}
"""What each figure of a run shows; the claims a figure answers add the thesis figure to its caption."""
CAMPAIGN_SOLVER = ("solver_failures", "fallbacks")
"""Solver statistics shown for every campaign beside its own metrics (with the solve times of ``timing.json``)."""
SOLVER_KEYS = re.compile(r"^(solve_time_|solver_|failures_|fallback)")
_UAV_KEY = re.compile(r"^(uav\d+)\.(.+)$")


@dataclass(frozen=True)
class Entry:
    """One scenario as the report plans it.

    Attributes
    ----------
    source : str
        The scenario's name or file, as handed to ``chase run``.
    name : str
        Its name (file stem): the folder names inside the report.
    description : str
    section : str
        The thesis section its description names (``"5.8.2"``), ``""`` for none.
    campaign : bool
        Whether it has a ``[campaign]`` table.
    controllers : tuple of str
        The controllers its campaign compares (``chase compare``): a mission whose variants are
        controller choices; empty otherwise (``chase mc``).
    variants : int
        Campaign variants.
    histograms : tuple of str
        The campaign's histogram metrics (its table rows).
    duration, quick_duration : float
        s, the closed loop's length in a full and in a ``--quick`` report.
    claims : tuple of Claim
        The thesis' results the scenario reproduces, and their rules.
    twin_of : str
        The scenario this one is a twin of (``twin_of`` in its file; ``""`` for none): shown side by side,
        and its ``relative`` claims judged on the ratio to the original.
    """

    source: str
    name: str
    description: str
    section: str
    campaign: bool = False
    controllers: tuple[str, ...] = ()
    variants: int = 0
    histograms: tuple[str, ...] = ()
    duration: float = 0.0
    quick_duration: float = 0.0
    claims: tuple[Claim, ...] = ()
    twin_of: str = ""


def _section_key(section: str) -> tuple[int, ...]:
    return tuple(int(x) for x in re.findall(r"\d+", section.split("-")[0])) if section else (10**6,)


def section_title(section: str) -> str:
    """``"Thesis 5.8.2: UAV tracking ..."``, or the heading of the scenarios no thesis section names."""
    if not section:
        return "Other scenarios"
    heading = THESIS_SECTIONS.get(section)
    return f"Thesis {section}: {heading}" if heading else f"Thesis {section}"


def cell(value: Any) -> str:
    """A table cell: numbers compact, pipes escaped."""
    if isinstance(value, bool):
        text = str(value).lower()
    elif isinstance(value, float):
        text = format_number(value) if math.isfinite(value) else str(value)
    else:
        text = str(value)
    return text.replace("|", "\\|")


def table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    """A markdown pipe table."""
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
            *("| " + " | ".join(cell(v) for v in row) + " |" for row in rows)]


def image(path: str, alt: str) -> str:
    return f"![{alt}]({quote(path)})"


def demote(markdown: str, levels: int) -> str:
    """``markdown`` with every heading ``levels`` deeper (at most ``######``)."""
    return re.sub(r"^(#{1,6})(?=\s)", lambda m: "#" * min(6, len(m.group(1)) + levels), markdown, flags=re.M)


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _uav_names(folder: Path) -> list[str]:
    """The UAVs' names from the run's resolved ``scenario.toml``."""
    try:
        with (folder / "scenario.toml").open("rb") as fh:
            uavs = tomllib.load(fh).get("uav", [])
    except (OSError, tomllib.TOMLDecodeError):
        return []
    return [str(u.get("name", f"uav{i}")) for i, u in enumerate(uavs if isinstance(uavs, list) else [uavs])]


def metric_rows(metrics: Mapping[str, Any], uav_names: Sequence[str]) -> tuple[list[str], list[list[Any]]]:
    """Head and rows of the metrics table: one row per metric, ``all`` then one column per UAV.

    Solver statistics are left out (:func:`solver_line`); ``uavN.metric`` keys go to UAV ``N``'s column.
    """
    rows: dict[str, dict[str, Any]] = {}
    columns: list[str] = []
    for key, value in metrics.items():
        if SOLVER_KEYS.match(key):
            continue
        m = _UAV_KEY.match(key)
        column, name = (m.group(1), m.group(2)) if m else ("all", key)
        if column not in columns:
            columns.append(column)
        rows.setdefault(name, {})[column] = value
    columns = sorted(columns, key=lambda c: (c != "all", int(c[3:]) if c != "all" else 0))
    names = {f"uav{i}": n for i, n in enumerate(uav_names)}
    head = ["metric", "unit", *[names.get(c, c) for c in columns]]
    return head, [[name, label_unit(name), *[values.get(c, "") for c in columns]] for name, values in rows.items()]


def solver_line(metrics: Mapping[str, Any]) -> str:
    """The run's solver statistics in one sentence."""
    if "solver_solves" not in metrics:
        return "No controller solves were recorded."
    parts = [f"{metrics['solver_solves']} solves, {metrics.get('solver_failures', 0)} failed, "
             f"{metrics.get('fallbacks', 0)} fallbacks"]
    detail = [f"{k} {v}" for k, v in metrics.items() if (k.startswith(("failures_", "fallback_"))) and v]
    if detail:
        parts.append("(" + ", ".join(detail) + ")")
    times = [f"{q} {1e3 * float(metrics[f'solve_time_{q}']):.3g} ms" for q in ("median", "p90", "max")
             if isinstance(metrics.get(f"solve_time_{q}"), (int, float))]
    text = "Solver statistics: " + " ".join(parts)
    return text + ("; CPU time per solve " + ", ".join(times) if times else "") + "."


def figures(root: Path, folder: str, claims: Sequence[Claim] = ()) -> list[str]:
    """Every PNG of ``folder``, the engine's generic figures first, each with its caption.

    A figure that a claim names (``figure``) says which thesis figure it answers.
    """
    paths = sorted((root / folder).glob("*.png"),
                   key=lambda p: (FIGURE_ORDER.index(p.stem) if p.stem in FIGURE_ORDER else len(FIGURE_ORDER),
                                  not p.stem.startswith("fig"), p.name))
    out = []
    for p in paths:
        answers = sorted({c.thesis for c in claims if c.figure == p.stem})
        what = FIGURE_CAPTIONS.get(p.stem) or (f"the distribution of {p.stem[5:]} over the runs, per variant"
                                               if p.stem.startswith("hist_") else p.stem.replace("_", " "))
        caption = f"*{p.stem.replace('_', ' ')}: {what}" + (f"; answers thesis {', '.join(answers)}" if answers
                                                            else "") + ".*"
        out += [image(f"{folder}/{p.name}", p.stem.replace("_", " ")), "", caption, ""]
    return out


def judgements(root: Path, entry: Entry, run: JobResult | None, campaign: JobResult | None,
               original: JobResult | None = None) -> list[Judgement]:
    """Every claim of ``entry`` judged on its run's or its campaign's output (``original``: the run of the scenario
    it is a twin of, for its ``relative`` claims)."""
    base = _read_json(root / original.job.out / "metrics.json") if original is not None and original.ok else None
    out = []
    for claim in entry.claims:
        result = campaign if claim.campaign else run
        if result is None or not result.ok:
            what = "campaign" if claim.campaign else "closed loop"
            note = f"the {what} {'did not run' if result is None else 'failed'}"
            out.append(Judgement(claim, "not comparable", None, claim.reproduced.describe(claim.thesis_value), note))
            continue
        out.append(judge(claim, _read_json(root / result.job.out / claim.file), base))
    return out


def _claim_metric(claim: Claim) -> str:
    """The metric a claim's path ends in (``variants.pd.metrics.thesis_energy_mean.mean`` -> ``thesis_energy_mean``)."""
    parts = [p for p in claim.metric.split(".") if p not in ("mean", "std", "median", "metrics", "variants")]
    return parts[-1] if parts else claim.metric


def _claim_unit(claim: Claim) -> str:
    """The unit of a claim's value: its metric's, none for a ratio of two means (``ratio_to_nmpc.<c>.s_utot``)."""
    return "" if any(p.startswith("ratio") for p in claim.metric.split(".")) else label_unit(_claim_metric(claim))


def _value(j: Judgement) -> str:
    if j.value is None:
        return "-"
    u = _claim_unit(j.claim)
    return f"{cell(j.value)} {u}".strip()


def verdict_rows(entry: Entry, js: Sequence[Judgement], link: bool = True) -> list[list[Any]]:
    """Rows of the claims table: experiment, thesis, claim, the thesis' number, ours, the rule, the verdict."""
    rows = []
    for j in js:
        c = j.claim
        name = f"[{entry.name}](#{slug(entry.name)})" if link else entry.name
        thesis = "-" if c.thesis_value is None else f"{cell(c.thesis_value)} {_claim_unit(c)}".strip()
        verdict = f"**{j.verdict}**" + (f" ({j.detail})" if j.detail else "")
        rows.append([name, c.thesis, c.text, thesis, _value(j), j.rule, verdict])
    return rows


CLAIM_HEAD = ("experiment", "thesis", "claim", "thesis' number", "ours", "reproduced if", "verdict")


def _status(result: JobResult | None) -> str:
    if result is None:
        return "not run"
    if result.ok:
        return f"completed in {result.wall_time:.1f} s (`chase {' '.join(result.job.argv)}`)"
    return (f"**failed** after {result.wall_time:.1f} s (`chase {' '.join(result.job.argv)}`): "
            f"`{result.error}`; its output is in [{result.job.log}]({quote(result.job.log)})")


TWIN_METRICS = ("termination", "duration", "dist_mean", "dist_max", "frac_in_range", "time_in_range",
                "min_sep_uav_target", "horiz_dist_mean", "targets_neutralised", "t_mission", "path_length",
                "control_effort", "acc_rms_error", "acc_rms_error_along", "acc_rms_error_lateral",
                "acc_rms_error_vertical", "bank_abs_max", "bank_rms_error", "pitch_min", "pitch_max", "throttle_mean",
                "throttle_saturated", "airspeed_min", "airspeed_max", "height_error_rms", "height_error_max",
                "solve_time_median", "solver_failures", "fallbacks")
"""What a twin's table sets beside its original: tracking, the mission, and what only the aircraft has."""


def twin_block(root: Path, entry: Entry, result: JobResult | None, original: JobResult | None) -> list[str]:
    """The twin beside its original: one row per metric of :data:`TWIN_METRICS` that either run has."""
    if result is None or not result.ok:
        return []
    ours = _read_json(root / result.job.out / "metrics.json") or {}
    theirs = (_read_json(root / original.job.out / "metrics.json") or {}) if original and original.ok else {}
    rows = [[m, label_unit(m), theirs.get(m, "-"), ours.get(m, "-")] for m in TWIN_METRICS if m in ours or m in theirs]
    status = "" if theirs else (" (not in this report)" if original is None else " (its run failed)")
    where = f"[{entry.twin_of}](#{slug(entry.twin_of)}){status}"
    return [f"#### {entry.name} beside {entry.twin_of}", "",
            f"The same experiment on the point mass ({where}) and on the JSBSim aircraft; the aircraft's own rows "
            "(acceleration error, attitude, throttle, height held) have no point-mass value.", "",
            *table(["metric", "unit", f"{entry.twin_of} (point mass)", f"{entry.name} (JSBSim)"], rows), ""]


HEADLINE = ("termination", "duration")
"""Metrics shown for every run beside those its claims read."""


def run_block(root: Path, entry: Entry, result: JobResult | None, js: Sequence[Judgement],
              original: JobResult | None = None) -> list[str]:
    """A scenario's subsection: description, status, claims, the metrics they read, solver statistics, figures; a
    twin's table beside ``original``, the run of the scenario it is a twin of."""
    lines = [f"### {entry.name}", "", entry.description or "(no description)", "", f"Run: {_status(result)}.", ""]
    if js:
        lines += [f"#### Claims of {entry.name}", "", *table(CLAIM_HEAD[1:], [r[1:] for r in
                                                                            verdict_rows(entry, js, False)]), ""]
    if result is None or not result.ok:
        return lines
    folder = result.job.out
    metrics = _read_json(root / folder / "metrics.json") or {}
    wanted = {*HEADLINE, *(c.metric for c in entry.claims if not c.campaign)}
    shown = {k: v for k, v in metrics.items() if k in wanted or _UAV_KEY.sub(r"\2", k) in wanted}
    lines += [f"Output: [{folder}]({quote(folder)}/): every metric in [metrics.json]({quote(folder)}/metrics.json), "
              "the log in `log.npz`, the resolved scenario in `scenario.toml`.", "", solver_line(metrics), ""]
    head, rows = metric_rows(shown, _uav_names(root / folder))
    lines += [f"#### Metrics of {entry.name} that bear on its claims", "", *table(head, rows), ""]
    if entry.twin_of:
        lines += twin_block(root, entry, result, original)
    lines += [f"#### Figures of {entry.name}", "", *figures(root, folder, entry.claims), ""]
    return lines


def _mean_cell(stats: Mapping[str, Any] | None) -> str:
    if not stats or stats.get("mean") is None:
        return "-"
    spread = f" ± {format_number(stats['std'])}" if stats.get("std") is not None else ""
    return f"{format_number(stats['mean'])}{spread} (n = {stats.get('n', 0)})"


def campaign_table(summary: Mapping[str, Any], timing: Mapping[str, Any] | None,
                   metrics: Sequence[str]) -> list[str]:
    """Per variant: runs completed and failed, mean ± std of ``metrics`` and of the solver statistics."""
    variants = list(summary.get("variants", {}))
    stats = {v: summary["variants"][v].get("metrics", {}) for v in variants}
    rows: list[list[Any]] = [["runs ok / failed", "",
                              *[f"{summary['variants'][v]['ok']} / {summary['variants'][v]['failed']}"
                                for v in variants]]]
    rows += [[m, label_unit(m), *[_mean_cell(stats[v].get(m)) for v in variants]] for m in (*metrics, *CAMPAIGN_SOLVER)
             if any(stats[v].get(m) for v in variants)]
    for key, label in (("solve_time_median", "solve_time_median (of a run)"),
                       ("solve_time_p90", "solve_time_p90 (of a run)"), ("wall_time", "wall time of a run")):
        if timing and any(timing.get(v, {}).get(key) for v in variants):
            rows.append([label, "s", *[_mean_cell(timing.get(v, {}).get(key)) for v in variants]])
    return table(["metric", "unit", *variants], rows)


def thesis_table(section: str) -> list[str]:
    """The thesis' own table of ``section`` (Table 5.1 or 7.1), rows its algorithms."""
    name, numbers = THESIS_TABLES[section]
    columns = list(next(iter(numbers.values())))
    return [f"The thesis' {name} (for reference):", "",
            *table(["thesis", *columns], [[row, *[numbers[row][c] for c in columns]] for row in numbers]), ""]


def campaign_block(root: Path, entry: Entry, result: JobResult | None, js: Sequence[Judgement] = ()) -> list[str]:
    """A scenario's campaign: status, its claims, per-variant table, the campaign's own tables, histograms."""
    runs = result.job.units // max(entry.variants, 1) if result else 0
    lines = [f"#### Monte Carlo campaign of {entry.name}: {runs} runs per variant", "",
             f"Campaign: {_status(result)}.", ""]
    if js:
        lines += [*table(CLAIM_HEAD[1:], [r[1:] for r in verdict_rows(entry, js, False)]), ""]
    if result is None or not result.ok:
        return lines + (thesis_table(entry.section) if entry.section in THESIS_TABLES else [])
    folder = result.job.out
    summary = _read_json(root / folder / "summary.json")
    lines += [f"Output: [{folder}]({quote(folder)}/) (`runs.sqlite`, `runs.csv`, `summary.json`, `timing.json`).", ""]
    if summary:
        metrics = entry.histograms or MAIN_METRICS
        lines += [*campaign_table(summary, _read_json(root / folder / "timing.json"), metrics), ""]
    for md in sorted((root / folder).glob("*.md")):
        if md.name in LEADING_TABLES:
            title = LEADING_TABLES[md.name]
            lines += [f"{title} of this campaign leads the report: [{title}](#{slug(title)}).", ""]
        else:
            lines += [demote(md.read_text().strip(), 4), ""]
    lines += [*figures(root, folder), ""]
    return lines


LEADING_TABLES = {"table_5_1.md": "Table 5.1", "comparison.md": "Table 7.1"}
"""The campaign tables that follow the claims at the top of the report, by file."""


def leading_tables(root: Path, campaigns: Mapping[str, JobResult]) -> list[str]:
    """Tables 5.1 and 7.1 from the campaigns that wrote them, each under its own heading."""
    lines = []
    for name, title in LEADING_TABLES.items():
        found = [r for r in campaigns.values() if r.ok and (root / r.job.out / name).is_file()]
        for r in found:
            lines += [f"## {title}", "", f"From the campaign [{r.job.name}](#{slug(r.job.name)}) "
                      f"([{r.job.out}]({quote(r.job.out)}/)).", "",
                      demote((root / r.job.out / name).read_text().strip(), 2), ""]
    return lines


def solver_overview(entries: Sequence[Entry], runs: Mapping[str, JobResult], root: Path) -> list[str]:
    """One row per closed loop: solves, failures, fallbacks, CPU time per solve."""
    rows = []
    for e in entries:
        result = runs.get(e.name)
        m = (_read_json(root / result.job.out / "metrics.json") or {}) if result and result.ok else {}
        ms = [f"{1e3 * float(m[k]):.3g}" if isinstance(m.get(k), (int, float)) else "-"
              for k in ("solve_time_median", "solve_time_p90", "solve_time_max")]
        rows.append([e.name, m.get("solver_solves", "-"), m.get("solver_failures", "-"), m.get("fallbacks", "-"),
                     *ms])
    return table(["scenario", "solves", "failures", "fallbacks", "median [ms]", "p90 [ms]", "max [ms]"], rows)


def deviations() -> list[str]:
    """``docs/deviations.md`` of the source tree, its headings below the report's section."""
    path = Path(__file__).resolve().parents[2] / "docs" / "deviations.md"
    try:
        text = path.read_text()
    except OSError:
        return [f"`docs/deviations.md` was not found beside the installed package ({path}); it is in the "
                "repository."]
    body = re.sub(r"\A#\s.*\n", "", text.strip() + "\n")
    return [demote(body.strip(), 1)]


def render_markdown(root: Path, entries: Sequence[Entry], results: Sequence[JobResult],
                    settings: Mapping[str, Any]) -> str:
    """The whole report as markdown (see the module docstring)."""
    runs = {r.job.name: r for r in results if r.job.kind == "run"}
    campaigns = {r.job.name: r for r in results if r.job.kind != "run"}
    failed = [r for r in results if not r.ok]
    sections: dict[str, list[Entry]] = {}
    for e in sorted(entries, key=lambda e: _section_key(e.section)):
        sections.setdefault(e.section, []).append(e)
    titles = [section_title(s) for s in sections]
    js = {e.name: judgements(root, e, runs.get(e.name), campaigns.get(e.name), runs.get(e.twin_of)) for e in entries}
    tables = leading_tables(root, campaigns)
    fixed = ["Results", *[t for t in LEADING_TABLES.values() if f"## {t}" in tables], "Solver statistics",
             "Deviations from the thesis", "Versions and machine", "Run times"]
    mode = ("a quick report: closed loops shortened as by `chase run --quick` and "
            f"{settings['runs']} runs per campaign variant, so its numbers are not the thesis' full experiments"
            if settings["quick"] else f"a full report: full-length closed loops and {settings['runs']} runs per "
            "campaign variant")
    every = [j for e in entries for j in js[e.name]]
    counts = ", ".join(f"{sum(j.verdict == v for j in every)} {v}" for v in VERDICTS)
    lines = ['# chase: reproduction of "Fixed-wing UAV Tracking of Evasive Targets in 3-Dimensional Space"', "",
             f"`{settings['command']}` started {settings['started']} and took {settings['wall_time'] / 60:.1f} min "
             f"on {machine()['cpu']} ({settings['jobs']} jobs at a time): {len(runs)} closed loops and "
             f"{len(campaigns)} Monte Carlo campaigns, {len(failed)} failed. This is {mode}.", "",
             "## Contents", "", *[f"- [{t}](#{slug(t)})" for t in [*fixed[:-4], *titles, *fixed[-4:]]], "",
             "## Results", "",
             f"Every result of the thesis that an experiment reproduces, judged on this report's data by the rule "
             f"its scenario file states (`[[claim]]`): {len(every)} claims, {counts}. A verdict other than "
             "reproduced carries its reason.", ""]
    lines += table(CLAIM_HEAD, [row for e in entries for row in verdict_rows(e, js[e.name])])
    unjudged = [e.name for e in entries if not e.claims]
    if unjudged:
        lines += ["", "No claim is stated for: " + ", ".join(f"[{n}](#{slug(n)})" for n in unjudged) + "."]
    lines += ["", *tables]
    for section, members in sections.items():
        lines += [f"## {section_title(section)}", ""]
        for e in members:
            lines += run_block(root, e, runs.get(e.name), [j for j in js[e.name] if not j.claim.campaign],
                               runs.get(e.twin_of))
            if e.campaign:
                lines += campaign_block(root, e, campaigns.get(e.name), [j for j in js[e.name] if j.claim.campaign])
    lines += ["## Solver statistics", "", "Every closed loop's controller solves: CPU time per solve, failed solves "
              "and the receding-horizon driver's fallbacks.", "", *solver_overview(entries, runs, root), "",
              "## Deviations from the thesis", "", *deviations(), "",
              "## Versions and machine", "", *table(["item", "value"], [*versions().items(), *machine().items()]),
              "", "## Run times", ""]
    lines += table(["job", "status", "wall time [s]", "CPU time [s]"],
                   [[f"chase {' '.join(r.job.argv)}", "ok" if r.ok else "failed", r.wall_time, r.cpu_time]
                    for r in results])
    spent = sum(r.cpu_time for r in results if math.isfinite(r.cpu_time))
    lines += ["", f"In all {spent / 60:.1f} CPU minutes in {settings['wall_time'] / 60:.1f} wall minutes on "
              f"{settings['jobs']} jobs (CPU time includes each job's worker processes; the wall time depends on "
              "what else the machine ran)."]
    return "\n".join(lines) + "\n"
