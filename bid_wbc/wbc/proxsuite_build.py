"""ProxQP's portable build: the one whose results do not depend on where memory lies.

The proxsuite wheel ships three builds of its bindings and ``import proxsuite`` picks the widest
the CPU runs (``proxsuite_pywrap_avx512``, ``_avx2``, else the portable ``proxsuite_pywrap``).
The vectorised builds sum in an order that depends on the alignment of the solver's own
workspace, which ``malloc`` places differently from process to process (with another
``PYTHONHASHSEED``, another allocation before the first solve): the same QP then gives results
that differ at about 1e-9, and a closed loop turns that into another motion at the first landing
(measured with proxsuite 0.8 on an AVX2 machine: 78 of 200 recorded biped3d ticks differed when
the heap was shifted, none with the portable build, which also solved them as fast).

:data:`proxqp` is the portable build's ``proxqp`` module.  The choice is made once, when
``proxsuite`` is first imported, by answering "no" to its instruction-set probe; the real probe
module is restored afterwards.  If something imported ``proxsuite`` before this module, its
choice stands (two builds cannot live in one process) and :data:`PORTABLE` is False.
"""
from __future__ import annotations

import sys
import types
import warnings

_PROBE = "proxsuite.instructionset"


def _import_portable():
    """Import ``proxsuite`` with its probe reporting neither AVX2 nor AVX-512."""
    if "proxsuite" in sys.modules:
        import proxsuite

        if proxsuite._submodule.__name__.rsplit(".", 1)[-1] != "proxsuite_pywrap":
            warnings.warn("proxsuite was imported before bid_wbc and chose its vectorised "
                          f"build ({proxsuite._submodule.__name__}): QP results may differ from "
                          "process to process; import bid_wbc first for reproducible runs",
                          RuntimeWarning, stacklevel=3)
        return proxsuite
    probe = types.ModuleType(_PROBE)
    probe.has_AVX512F = probe.has_AVX2 = lambda: False
    sys.modules[_PROBE] = probe
    try:
        import proxsuite
    finally:
        if sys.modules.get(_PROBE) is probe:
            del sys.modules[_PROBE]
        if getattr(sys.modules.get("proxsuite"), "instructionset", None) is probe:
            del sys.modules["proxsuite"].instructionset
    return proxsuite


_proxsuite = _import_portable()
BUILD: str = _proxsuite._submodule.__name__.rsplit(".", 1)[-1]
"""Name of the loaded build (``proxsuite_pywrap`` is the portable one)."""
PORTABLE: bool = BUILD == "proxsuite_pywrap"
"""Whether the portable build is in use (False when proxsuite was imported first elsewhere)."""
proxqp = _proxsuite.proxqp
