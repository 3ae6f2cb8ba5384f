"""C code generation of CasADi functions, compiled once and cached on disk.

The cache key is the SHA-256 of the generated C source together with the
compiler command, so a changed model, config or flag can never load stale
code: different expressions generate different source. The cache folder is
``$DCC_PLANNER_CACHE`` or ``~/.cache/dcc_planner_ros``.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca


def cache_dir() -> Path:
    """Where compiled libraries are kept."""
    root = os.environ.get("DCC_PLANNER_CACHE") or Path.home() / ".cache" / "dcc_planner_ros"
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str | None:
    """A C compiler on PATH, or None (then the virtual machine is used)."""
    for cc in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


class CompileStats:
    """Time spent generating and compiling (reported apart from cycle times)."""

    compile_s = 0.0


def compile_functions(functions: list[ca.Function], name: str, opt: str = "-O1",
                      verbose: bool = False, return_path: bool = False):
    """The same functions, loaded from a compiled shared library (built once, then cached).

    With ``return_path`` the library's path is returned instead (for ``nlpsol(name, "ipopt", path)``).
    """
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set CC or install gcc)")
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for f in functions:
            gen.add(f)
        src = Path(tmp) / f"{name}.c"
        gen.generate(str(Path(tmp)) + os.sep)
        code = src.read_text()
    cmd = [cc, opt, "-fPIC", "-shared", "-march=native"]
    key = hashlib.sha256((code + " ".join(cmd) + ca.__version__).encode()).hexdigest()[:20]
    lib = cache_dir() / f"{name}_{key}.so"
    if not lib.is_file():
        with open(cache_dir() / f".{name}_{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)   # one builder per library: the others wait, then load it
            if not lib.is_file():
                _build(cmd, code, name, key, lib, verbose)
    if return_path:
        return str(lib)
    return [ca.external(f.name(), str(lib)) for f in functions]


def _build(cmd: list[str], code: str, name: str, key: str, lib: Path, verbose: bool) -> None:
    """Compile `code` into `lib`."""
    t1 = time.perf_counter()
    work = cache_dir() / f".{name}_{key}_{os.getpid()}"
    work.mkdir(exist_ok=True)
    c_file = work / f"{name}.c"
    c_file.write_text(code)
    out = work / "lib.so"
    res = subprocess.run(cmd + [str(c_file), "-o", str(out), "-lm"], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"compiling {name} failed: {res.stderr[-2000:]}")
    os.replace(out, lib)  # atomic: concurrent builders never see a half-written library
    shutil.rmtree(work, ignore_errors=True)
    CompileStats.compile_s += time.perf_counter() - t1
    if verbose:
        print(f"compiled {name} in {time.perf_counter() - t1:.1f} s -> {lib}")
