"""A small seeded closed loop standing in for the engine in the campaign tests.

Pure pursuit in the plane: the pursuer flies at constant speed straight at an evader whose
heading performs a random walk driven by the run's seed. Overrides are validated like the
engine's (unknown key or non-finite value: one-line ``ValueError``), so a campaign sees the same
kinds of failure. Run as a script it executes a campaign, for the kill-and-resume test.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

DEFAULTS: dict[str, Any] = {
    "uav.pos": [0.0, 0.0],  # m
    "uav.speed": 15.0,  # m/s
    "target.pos": [200.0, 50.0],  # m
    "target.speed": 8.0,  # m/s
    "target.turn_std": 0.4,  # rad/sqrt(s), heading random walk
    "capture_radius": 5.0,  # m
    "dt": 0.1,  # s
    "steps": 300,
}

CAMPAIGN_TABLE: dict[str, Any] = {
    "runs": 6,
    "randomise": {
        "uav.pos": {"low": [-50.0, -50.0], "high": [50.0, 50.0]},
        "target.speed": {"low": 6.0, "high": 9.0},
        "target.turn_std": {"mean": 0.4, "std": 0.1},
    },
    "variants": {"slow": {"uav.speed": 11.0}, "fast": {"uav": {"speed": 16.0}}},
}


def _config(overrides: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    cfg = dict(DEFAULTS)
    for key, value in overrides:
        if key not in cfg:
            raise ValueError(f"{key}: unknown key")
        cfg[key] = value
    for key in ("uav.speed", "target.speed", "capture_radius", "dt"):
        x = float(cfg[key])
        if not math.isfinite(x) or x <= 0:
            raise ValueError(f"{key}: must be finite and > 0, got {cfg[key]!r}")
    if not np.all(np.isfinite(cfg["uav.pos"] + cfg["target.pos"])):
        raise ValueError("pos: must be finite")
    return cfg


def run(scenario: str, overrides: tuple[tuple[str, Any], ...], seed: int, quick: bool) -> dict[str, float | str]:
    """One closed loop; metrics: area under the distance, min/final/mean distance, capture."""
    cfg = _config(overrides)
    rng = np.random.default_rng(seed)
    dt, steps = float(cfg["dt"]), int(cfg["steps"]) // (4 if quick else 1)
    p = np.array(cfg["uav.pos"], dtype=float)
    q = np.array(cfg["target.pos"], dtype=float)
    heading = rng.uniform(0.0, 2.0 * math.pi)
    d = np.empty(steps + 1)
    d[0] = np.linalg.norm(q - p)
    for k in range(steps):
        heading += cfg["target.turn_std"] * math.sqrt(dt) * rng.standard_normal()
        q = q + cfg["target.speed"] * dt * np.array([math.cos(heading), math.sin(heading)])
        los = q - p
        dist = np.linalg.norm(los)
        p = p + los / dist * min(cfg["uav.speed"] * dt, dist)
        d[k + 1] = np.linalg.norm(q - p)
    captured = np.flatnonzero(d <= cfg["capture_radius"])
    return {
        "area": float(np.sum(0.5 * (d[1:] + d[:-1])) * dt),
        "d_min": float(d.min()),
        "d_final": float(d[-1]),
        "d_mean": float(d.mean()),
        "t_capture": float(captured[0] * dt) if captured.size else math.nan,
        "outcome": "captured" if captured.size else "escaped",
    }


def main() -> None:
    """``python -m tests.support.campaign_standin OUT --runs N --workers W [--resume]``."""
    from chase.scenarios.campaigns.runner import run_campaign
    from chase.scenarios.config.campaign import CampaignSpec
    from tests.support.campaign_standin import run as importable_run

    parser = argparse.ArgumentParser()
    parser.add_argument("out", type=Path)
    parser.add_argument("--runs", type=int, required=True)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--steps", type=int, default=DEFAULTS["steps"])
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args()
    table = dict(CAMPAIGN_TABLE, variants={"slow": {"uav.speed": 11.0, "steps": args.steps},
                                       "fast": {"uav.speed": 16.0, "steps": args.steps}})
    run_campaign("standin", CampaignSpec.from_table(table), importable_run, args.out, runs=args.runs,
                 workers=args.workers, resume=args.resume)


if __name__ == "__main__":
    main()
