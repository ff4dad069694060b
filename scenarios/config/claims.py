"""What each thesis experiment claims, and the rule that judges our run of it: the ``[[claim]]`` tables.

A scenario file states, beside its parameters, the thesis' results it reproduces::

    [[claim]]
    thesis = "Fig. 3.10"                       # where the thesis shows it
    figure = "trajectories"                    # our figure that shows it (optional)
    text = "The UAV closes in and keeps the target within a tracking orbit"
    metric = "horiz_dist_mean_after_300"       # dotted path into the output file below
    file = "metrics.json"                      # the run's (default), or a campaign's: summary.json, table_5_1.json
    thesis_value = 150.0                       # the thesis' number, where it prints one (optional)
    reproduced = { below = 300.0 }             # the rule that makes it "reproduced"
    direction = { below = 1000.0 }             # a weaker rule: "direction only" (optional)
    reason = "..."                             # why it is not reproduced, measured, when it is not
    relative = true                            # judge ours / the original's same metric (a twin, below)

A scenario that is the twin of another (the same experiment on another plant, e.g. a JSBSim aircraft
for the point mass) names it at the top level, ``twin_of = "ch3-zigzag"`` (:func:`split_twin`); its
claims with ``relative = true`` are judged on the ratio of its value to the original's in the same
report, and the report shows the two runs side by side.

A rule is a table of bounds that must all hold: ``below``, ``above`` (strict), ``at_most``,
``at_least``, ``between = [lo, hi]``, ``equals``, and ``within`` (a relative distance to
``thesis_value``, ``|ours - thesis| <= within * |thesis|``). :func:`judge` gives one of
:data:`VERDICTS` from the measured value: "reproduced" when ``reproduced`` holds, else "direction
only" when ``direction`` holds, else "not reproduced"; "not comparable" when the value is absent,
not a number, or the claim says so (``comparable = false``, with its reason). A verdict that is not
"reproduced" shows its ``reason``: a thesis inconsistency, a deviation (``docs/deviations.md``) or a
limit of ours, with the number it was measured by.

The tables are not part of a run: the loader takes them out (:func:`split_claims`) and checks
them like every other table, so a typo in a claim is an error of the file.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from chase.scenarios.config.schema import build, join

VERDICTS = ("reproduced", "direction only", "not reproduced", "not comparable")
OUTPUT_FILES = ("metrics.json", "summary.json", "table_5_1.json", "comparison.json", "breakaway.json")
"""The files a claim may read: the run's metrics, or its campaign's summary and tables."""


@dataclass(frozen=True)
class Rule:
    """Bounds that must all hold for the measured value (unset bounds are not checked)."""

    below: float | None = None
    above: float | None = None
    at_most: float | None = None
    at_least: float | None = None
    between: tuple[float, float] | None = None
    equals: float | None = None
    within: float | None = None  # relative distance to the claim's thesis_value

    def __post_init__(self) -> None:
        bounds = [getattr(self, f) for f in ("below", "above", "at_most", "at_least", "between", "equals", "within")]
        if all(b is None for b in bounds):
            raise ValueError("a rule needs at least one bound (below, above, at_most, at_least, between, equals, "
                             "within)")
        if self.between is not None and not self.between[0] <= self.between[1]:
            raise ValueError(f"between: must be [lo, hi] with lo <= hi, got {list(self.between)}")
        if self.within is not None and not self.within >= 0:
            raise ValueError(f"within: must be >= 0, got {self.within!r}")

    def holds(self, value: float, thesis_value: float | None) -> bool:
        """Whether ``value`` satisfies every bound."""
        checks = [
            self.below is None or value < self.below,
            self.above is None or value > self.above,
            self.at_most is None or value <= self.at_most,
            self.at_least is None or value >= self.at_least,
            self.between is None or self.between[0] <= value <= self.between[1],
            self.equals is None or value == self.equals,
            self.within is None or (thesis_value is not None
                                    and abs(value - thesis_value) <= self.within * abs(thesis_value)),
        ]
        return all(checks)

    def describe(self, thesis_value: float | None = None) -> str:
        """The rule in words: ``"< 300"``, ``"within 10 % of 0.92"``."""
        parts = []
        for name, sign in (("below", "<"), ("above", ">"), ("at_most", "<="), ("at_least", ">="), ("equals", "=")):
            if getattr(self, name) is not None:
                parts.append(f"{sign} {_number(getattr(self, name))}")
        if self.between is not None:
            parts.append(f"in [{_number(self.between[0])}, {_number(self.between[1])}]")
        if self.within is not None:
            parts.append(f"within {100 * self.within:g} % of {_number(thesis_value)}")
        return " and ".join(parts)


@dataclass(frozen=True)
class Claim:
    """One result of the thesis and how our run of the experiment is judged on it (module docstring)."""

    thesis: str  # where the thesis shows it: a figure, a table, a section
    text: str  # the claim in words
    metric: str  # dotted path into `file`
    reproduced: Rule
    file: str = "metrics.json"
    thesis_value: float | None = None  # the thesis' number, in the metric's unit
    direction: Rule | None = None
    reason: str = ""  # why it is not reproduced (measured), shown beside any other verdict
    figure: str = ""  # the run's figure that shows it (a PNG's stem, e.g. "trajectories"), for its caption
    comparable: bool = True  # False: the thesis gives nothing ours can be measured against (say why in reason)
    relative: bool = False  # judged on ours / the twin's original's value of the same metric

    def __post_init__(self) -> None:
        for name in ("thesis", "text", "metric"):
            if not str(getattr(self, name)).strip():
                raise ValueError(f"{name}: must not be empty")
        if self.file not in OUTPUT_FILES:
            raise ValueError(f"file: must be one of {', '.join(OUTPUT_FILES)}, got {self.file!r}")
        if self.thesis_value is not None and not math.isfinite(self.thesis_value):
            raise ValueError(f"thesis_value: must be finite, got {self.thesis_value!r}")
        if not self.comparable and not self.reason.strip():
            raise ValueError("reason: a claim that is not comparable must say why")
        if self.relative and self.campaign:
            raise ValueError("relative: only a run's metrics.json is compared with its original's")
        for rule in (self.reproduced, self.direction):
            if rule is not None and rule.within is not None and self.thesis_value is None:
                raise ValueError("within: needs the claim's thesis_value")

    @property
    def campaign(self) -> bool:
        """Whether the claim is judged on the experiment's campaign (not its single closed loop)."""
        return self.file != "metrics.json"


@dataclass(frozen=True)
class Judgement:
    """A claim's verdict: one of :data:`VERDICTS`, the value it was judged on and the rule applied."""

    claim: Claim
    verdict: str
    value: float | None
    rule: str
    note: str = ""  # why there is no value to judge (the run failed), replacing the claim's reason

    @property
    def detail(self) -> str:
        """The reason, for any verdict but "reproduced"."""
        return "" if self.verdict == "reproduced" else (self.note or self.claim.reason)


def lookup(doc: Mapping[str, Any] | None, path: str) -> Any:
    """The value at dotted ``path`` of ``doc``; a key may itself hold dots (``uav0.dist_mean``), longest first."""
    if doc is None:
        return None
    if path in doc:
        return doc[path]
    parts = path.split(".")
    for i in range(len(parts) - 1, 0, -1):
        head = ".".join(parts[:i])
        if head in doc and isinstance(doc[head], Mapping):
            return lookup(doc[head], ".".join(parts[i:]))
    return None


def _as_number(value: Any) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)) and math.isfinite(value):
        return float(value)
    return None


def judge(claim: Claim, doc: Mapping[str, Any] | None, original: Mapping[str, Any] | None = None) -> Judgement:
    """Judge ``claim`` on the output ``doc`` (the parsed ``claim.file``; ``None`` when it was not produced).

    A ``relative`` claim is judged on ``doc``'s value over ``original``'s (the metrics of the run the scenario
    is the twin of; ``None``: not run, and the claim is not comparable).
    """
    value = _as_number(lookup(doc, claim.metric))
    rule = claim.reproduced.describe(claim.thesis_value)
    if claim.relative:
        base = _as_number(lookup(original, claim.metric))
        if value is None or not base:
            note = "needs the original's run beside it (chase report runs both)" if original is None else \
                f"the original's {claim.metric} is {'0' if base == 0 else 'missing'}"
            return Judgement(claim, "not comparable", None, rule, note)
        value = value / base
    if not claim.comparable or value is None:
        return Judgement(claim, "not comparable", value, rule)
    if claim.reproduced.holds(value, claim.thesis_value):
        return Judgement(claim, "reproduced", value, rule)
    if claim.direction is not None and claim.direction.holds(value, claim.thesis_value):
        return Judgement(claim, "direction only", value, claim.direction.describe(claim.thesis_value))
    return Judgement(claim, "not reproduced", value, rule)


def parse_claims(value: Any, path: str = "claim") -> tuple[Claim, ...]:
    """The validated ``[[claim]]`` tables of a scenario file (``ValueError`` naming the key path)."""
    if value is None:
        return ()
    items = value if isinstance(value, list) else [value]
    return tuple(build(Claim, item, join(path, i)) for i, item in enumerate(items))


def split_claims(table: dict[str, Any]) -> tuple[Claim, ...]:
    """Take the ``[[claim]]`` tables out of a parsed scenario ``table`` (in place) and validate them."""
    return parse_claims(table.pop("claim", None))


def split_twin(table: dict[str, Any]) -> str:
    """Take ``twin_of`` out of a parsed scenario ``table`` (in place): the scenario this one is a twin of, or ``""``."""
    twin = table.pop("twin_of", "")
    if not isinstance(twin, str):
        raise ValueError(f"twin_of: must be the name of a bundled scenario, got {twin!r}")
    return twin


def _number(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"
