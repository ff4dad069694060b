"""Optional C code generation of an nlpsol, with a compiled-library cache.

The functions an nlpsol evaluates (objective, constraints, their gradient,
Jacobian and Lagrangian Hessian) are generated as C
(``Function.generate_dependencies``), compiled once with the system C compiler
into a shared library, and loaded by ``casadi.nlpsol`` from that library on
every later build, so the compile cost is paid once per machine.

The cache key is a SHA-256 over everything that determines the library: the
NLP's expression graph (expanded to SX on fresh symbols, so the names Opti gives
its symbols do not enter), the plugin, the plugin-independent options that
shape the derivatives (``expand``, ``hessian_approximation``, ...), the CasADi
version, the compiler and its flags. Libraries live in ``CHASE_CACHE_DIR``, or
``~/.cache/chase`` if it is unset, as ``<key>.so``.
"""
from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import casadi as ca

log = logging.getLogger(__name__)

CC_FLAGS = ("-O2", "-fPIC", "-shared")
PLUGINS_WITH_LIBRARIES = ("ipopt", "sqpmethod")


def cache_dir() -> Path:
    """The library folder: ``$CHASE_CACHE_DIR``, or ``~/.cache/chase``."""
    env = os.environ.get("CHASE_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "chase"


def _compiler() -> str:
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise RuntimeError(f"codegen: C compiler {cc!r} not found (set CC)")
    return cc


def _derivative_options(opts: Mapping[str, Any]) -> dict[str, Any]:
    """The options that shape the generated functions (not the plugin's own, ``plugin.*``, nor printing)."""
    return {k: v for k, v in sorted(opts.items()) if "." not in k and k not in ("print_time", "error_on_fail")}


def structure_key(nlp: Mapping[str, ca.MX], plugin: str, opts: Mapping[str, Any]) -> str:
    """Hex SHA-256 of the problem's structure, plugin, derivative options, CasADi version and compiler."""
    graph = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).expand()
    x, p = ca.SX.sym("x", graph.size1_in(0)), ca.SX.sym("p", graph.size1_in(1))
    canonical = ca.Function("nlp", [x, p], graph.call([x, p]))
    version = ca.__version__  # type: ignore[attr-defined]  # casadi's stubs omit what its __init__ sets
    h = hashlib.sha256()
    for part in (canonical.serialize(), plugin, repr(_derivative_options(opts)), version,
                 _compiler(), " ".join(CC_FLAGS)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def compiled_library(nlp: Mapping[str, ca.MX], plugin: str, opts: Mapping[str, Any],
                     folder: Path | None = None) -> tuple[Path, bool]:
    """The shared library of ``nlp``'s functions for ``plugin``, compiled unless cached.

    Parameters
    ----------
    nlp : mapping
        ``{"x", "p", "f", "g"}`` as for ``casadi.nlpsol``.
    plugin : str
        ``"ipopt"`` or ``"sqpmethod"`` (fatrop's structure detection needs the
        symbolic problem, so it cannot load a library).
    opts : mapping
        The nlpsol options the library is built for.
    folder : Path, optional
        Cache folder; :func:`cache_dir` if omitted.

    Returns
    -------
    tuple of (Path, bool)
        The library and whether it was compiled by this call (false on a cache hit).
    """
    if plugin not in PLUGINS_WITH_LIBRARIES:
        raise ValueError(f"codegen: supported for {', '.join(PLUGINS_WITH_LIBRARIES)}, got {plugin!r}")
    folder = cache_dir() if folder is None else Path(folder)
    library = folder / f"{structure_key(nlp, plugin, opts)}.so"
    if library.exists():
        return library, False
    folder.mkdir(parents=True, exist_ok=True)
    solver = ca.nlpsol("codegen", plugin, dict(nlp), dict(opts))
    generator = ca.CodeGenerator("nlp", {"with_header": False})
    generator.add(solver.oracle())  # the loader finds the library's functions by the oracle's name, "nlp"
    for function in solver.get_function():
        generator.add(solver.get_function(function))
    # Build in a private folder and rename into place, so concurrent workers never load a partial file.
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        source = Path(generator.generate(f"{tmp}/"))
        built = Path(tmp) / "nlp.so"
        subprocess.run([_compiler(), *CC_FLAGS, str(source), "-o", str(built), "-lm"], check=True,
                       capture_output=True)
        os.replace(built, library)
    log.info("codegen: compiled %s", library)
    return library, True


def library_nlpsol(name: str, plugin: str, library: Path, opts: Mapping[str, Any]) -> ca.Function:
    """An nlpsol that evaluates the problem from a compiled library (``expand`` does not apply)."""
    return ca.nlpsol(name, plugin, str(library), {k: v for k, v in opts.items() if k != "expand"})
