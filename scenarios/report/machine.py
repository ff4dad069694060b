"""What a report ran on: the library versions, the interpreter and the machine."""
from __future__ import annotations

import os
import platform
import sys
from importlib import metadata
from pathlib import Path

PACKAGES = ("chase", "casadi", "numpy", "scipy", "osqp", "matplotlib", "tqdm", "dask")


def versions() -> dict[str, str]:
    """Python and each package of :data:`PACKAGES` (``"not installed"`` when absent)."""
    out = {"python": f"{platform.python_version()} ({platform.python_implementation()}, {sys.executable})"}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo`` on Linux, else what :mod:`platform` knows."""
    info = Path("/proc/cpuinfo")
    if info.exists():
        for line in info.read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Hardware", "Processor") and value.strip():
                return value.strip()
    return platform.processor() or platform.machine() or "unknown"


def memory() -> str:
    """Total memory from ``/proc/meminfo`` (GiB), or ``"unknown"``."""
    info = Path("/proc/meminfo")
    if info.exists():
        for line in info.read_text().splitlines():
            if line.startswith("MemTotal:"):
                return f"{int(line.split()[1]) / 2**20:.1f} GiB"
    return "unknown"


def machine() -> dict[str, str]:
    """Operating system, CPU, usable cores (``nproc``), memory and the load when the report started."""
    out = {"system": platform.platform(), "cpu": cpu_model(), "nproc": str(len(os.sched_getaffinity(0)))
           if hasattr(os, "sched_getaffinity") else str(os.cpu_count()), "memory": memory()}
    if hasattr(os, "getloadavg"):
        out["load average (1, 5, 15 min)"] = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return out
