"""C code generation of CasADi functions, compiled once and cached on disk.

The cache key (:func:`library_key`) is the SHA-256 of the generated C source together with the
compiler command, CasADi's version and the machine's architecture, so a changed model, config or
flag can never load stale code: different expressions generate different source. The cache folder
is ``$DCC_PLANNER_CACHE`` or ``~/.cache/dcc_planner_ros``.

The flags (:data:`COMPILE_FLAGS`) make the same machine code on every CPU of an architecture: no
``-march=native``, which let the compiler use whatever the building CPU has, so that a library in a
cache shared with an older CPU stopped it with an illegal instruction; and ``-ffp-contract=off``, so
that no a * b + c is fused into one rounding on a CPU with FMA (GCC fuses from -O2 where the target
has it, AArch64 always). At -O1 the functions then round as CasADi's virtual machine does, on any
instruction set (test_codegen.py).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import platform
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


COMPILE_FLAGS = ("-fPIC", "-shared", "-ffp-contract=off")
"""The compiler's flags besides the optimisation level (see the module's docstring)."""


def compile_command(cc: str, opt: str = "-O1", flags: tuple[str, ...] = COMPILE_FLAGS) -> list[str]:
    """The command that compiles a generated source into a shared library (before its files)."""
    return [cc, opt, *flags]


def library_key(code: str, cmd: list[str]) -> str:
    """The cache key of the library compiled from `code` by `cmd`."""
    text = code + " ".join(cmd) + ca.__version__ + platform.machine()
    return hashlib.sha256(text.encode()).hexdigest()[:20]


class CompileStats:
    """Time spent generating and compiling (reported apart from cycle times)."""

    compile_s = 0.0


def compile_functions(functions: list[ca.Function], name: str, opt: str = "-O1",
                      verbose: bool = False, return_path: bool = False, flags: tuple[str, ...] = COMPILE_FLAGS):
    """The same functions, loaded from a compiled shared library (built once, then cached).

    With ``return_path`` the library's path is returned instead (for ``nlpsol(name, "ipopt", path)``);
    `flags` replace COMPILE_FLAGS (the tests compile for another instruction set with them).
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
    cmd = compile_command(cc, opt, flags)
    key = library_key(code, cmd)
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
