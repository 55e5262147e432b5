"""Build of the compiled whole-body tick ``bid_wbc.wbc._tick`` (C++ through nanobind; the rest of
the package is configured in pyproject.toml).

The extension is optional: when its build requirements are missing (``pip install
--no-build-isolation`` in an environment without nanobind, Eigen or the Pinocchio / ProxSuite
headers), when ``BID_WBC_NO_COMPILE=1`` is set, or when the compiler fails, the package installs
without it and runs the Python path (``bid_wbc.wbc.compiled`` says so in one line).

Headers and libraries come from the build environment (pyproject.toml's [build-system]
requires): ``libpinocchio`` and ``proxsuite`` ship theirs, and Boost's, under
``site-packages/cmeel.prefix``; ``cmeel-eigen`` ships Eigen there; nanobind is compiled in.
Flags: -O2 for generic x86-64 (no -march=native, no AVX, no FMA: the arithmetic of ProxQP's
portable build that the Python path loads, and results that do not depend on the CPU or on
memory alignment).  The sources compile in parallel (one job per core, at most 4).
"""
from __future__ import annotations

import os
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SOURCE_DIR = Path("bid_wbc", "wbc", "_tick")
# longest compile first: the jobs then end together
SOURCES = ["dense_qp.cpp", "load_model.cpp", "pin_state.cpp", "tick.cpp"]
FLAGS = ["-std=c++17", "-O2", "-march=x86-64", "-mtune=generic", "-ffp-contract=off", "-g0",
         "-fvisibility=hidden", "-fno-strict-aliasing", "-Wno-deprecated-declarations",
         "-Wno-unused-variable", "-Wno-sign-compare"]
DEFINES = [("NDEBUG", None), ("NB_COMPACT_ASSERTIONS", None),
           ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),  # link libpinocchio_default's code
           ("BOOST_MPL_LIMIT_LIST_SIZE", "30"), ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
           ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None), ("BOOST_FUSION_INVOKE_MAX_ARITY", "12")]


def _say(message: str) -> None:
    print(f"bid-wbc build: {message}", file=sys.stderr)


def _find(relative: str) -> Path | None:
    """The first ``cmeel.prefix`` on sys.path that holds ``relative``."""
    for entry in sys.path:
        prefix = Path(entry or ".") / "cmeel.prefix"
        if (prefix / relative).exists():
            return prefix
    return None


def _configure() -> tuple[Extension | None, str]:
    """The extension, or None and why it is not built."""
    if os.environ.get("BID_WBC_NO_COMPILE", "") not in ("", "0"):
        return None, "BID_WBC_NO_COMPILE is set"
    try:
        import nanobind
    except ImportError:
        return None, "nanobind is not installed in the build environment"
    nb_dir = Path(nanobind.include_dir()).parent
    needed = {"pinocchio": "include/pinocchio/config.hpp",
              "proxsuite": "include/proxsuite/config.hpp",
              "eigen (cmeel-eigen)": "include/eigen3/Eigen/Core",
              "boost": "include/boost/version.hpp",
              "libpinocchio_default": "lib/libpinocchio_default.so",
              "libboost_serialization": "lib/libboost_serialization.so"}
    prefixes = {}
    for name, relative in needed.items():
        prefix = _find(relative)
        if prefix is None:
            return None, f"{name} ({relative}) not found under a cmeel.prefix on sys.path"
        prefixes[name] = prefix
    includes = [str(nb_dir / "include"), str(nb_dir / "ext" / "robin_map" / "include"),
                str(prefixes["eigen (cmeel-eigen)"] / "include" / "eigen3")]
    includes += sorted({str(prefixes[n] / "include") for n in ("pinocchio", "proxsuite", "boost")})
    libraries = sorted({str(prefixes[n] / "lib")
                        for n in ("libpinocchio_default", "libboost_serialization")})
    sources = [str(SOURCE_DIR / name) for name in SOURCES]
    sources.append(str(nb_dir / "src" / "nb_combined.cpp"))
    extension = Extension(
        "bid_wbc.wbc._tick", sources, include_dirs=includes, define_macros=DEFINES,
        library_dirs=libraries, libraries=["pinocchio_default", "boost_serialization"],
        # an installed package finds the libraries beside it; an editable checkout through the
        # ones `import pinocchio` loaded (bid_wbc.wbc.compiled imports it first)
        runtime_library_dirs=["$ORIGIN/../../cmeel.prefix/lib"],
        extra_compile_args=FLAGS, language="c++")
    return extension, ""


def _parallel_compile(self, sources, output_dir=None, macros=None, include_dirs=None, debug=0,
                      extra_preargs=None, extra_postargs=None, depends=None):
    """distutils' CCompiler.compile, one thread per source (the compiles are processes)."""
    macros, objects, extra_postargs, pp_opts, build = self._setup_compile(
        output_dir, macros, include_dirs, sources, depends, extra_postargs)
    cc_args = self._get_cc_args(pp_opts, debug, extra_preargs)

    def one(obj):
        src, ext = build[obj]
        self._compile(obj, src, ext, cc_args, extra_postargs, pp_opts)

    jobs = max(1, min(4, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                      else (os.cpu_count() or 1)))
    with ThreadPoolExecutor(jobs) as pool:
        list(pool.map(one, objects))
    return objects


class OptionalBuildExt(build_ext):
    """build_ext that compiles the sources in parallel and leaves the extension out, with a
    message, when it cannot be built."""

    def build_extensions(self):
        import types

        self.compiler.compile = types.MethodType(_parallel_compile, self.compiler)
        # Python's own CFLAGS (e.g. -O3 -g) come first; ours override them
        for extension in self.extensions:
            try:
                self.build_extension(extension)
            except Exception as exc:  # noqa: BLE001 - optional: the Python path runs instead
                _say(f"the compiled whole-body tick was not built ({type(exc).__name__}: "
                     f"{exc}); bid_wbc runs its Python path")


extension, reason = _configure()
if extension is None:
    _say(f"the compiled whole-body tick is not built: {reason}; bid_wbc runs its Python path")

setup(ext_modules=[extension] if extension is not None else [],
      cmdclass={"build_ext": OptionalBuildExt})
