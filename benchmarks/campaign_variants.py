"""Summary and reports of a many-variant campaign against its runs: ``ch5-adaptive``'s six variants and Table 5.1.

``chase bench --scaling`` times the campaign files of a one-variant ``demo-pursuit`` campaign, for
which no chapter report applies. This is the same measurement
(:func:`chase.scenarios.cli.scaling.campaign_points`: a fresh spawned process per size, rows
beyond ``--real`` real quick runs of each variant repeated under new run indices) on the
``ch5-adaptive`` campaign: six variants, so six rows per run, and Table 5.1's report with its
figures. Printed per size: the store's, the summary's and the reports' wall time (s) and the
child's peak resident memory (MiB).

Run ``python benchmarks/campaign_variants.py [--runs 100 1000 10000] [--real 2]`` from anywhere;
10,000 runs store 60,000 rows one durable transaction each, some minutes.
"""
from __future__ import annotations

import argparse

from chase.scenarios.campaigns.monte_carlo import plan_campaign
from chase.scenarios.cli.scaling import campaign_points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, nargs="+", default=[100, 1_000, 10_000], help="runs per variant")
    parser.add_argument("--real", type=int, default=2, help="real quick runs of each variant")
    args = parser.parse_args()
    plan = plan_campaign("ch5-adaptive", quick=True)
    points, real, wall = campaign_points(plan.source, plan.spec, args.runs, args.real)
    print(f"ch5-adaptive --quick, {len(plan.spec.variants)} variants; {len(real)} real runs in {wall:.1f} s")
    for p in points:
        print(f"{p['runs']:>6} runs ({p['rows']} rows): store {p['store_s']:.1f} s, summary {p['summary_s']:.1f} s, "
              f"reports {p['report_s']:.1f} s ({p['reports']} files), summary + reports {p['summary_report_s']:.1f} s "
              f"({p['summary_report_cpu_s']:.1f} s CPU); peak {p['rss_peak_mib']:.0f} MiB "
              f"(at start {p['rss_start_mib']:.0f})")


if __name__ == "__main__":
    main()
