"""The bare floor the benchmarks measure v2gctl against: the feeder in a plain OpenDSS context,
built as the engine builds it (regulator and capacitor controls held, the engine's solver
settings, the hubs as three-phase constant-PQ generators), with nothing of v2gctl's around it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def compile_bare(dss: Any, master: str | Path, buses: tuple[str, ...] | list[str]) -> Any:
    """Compile ``master`` with hub generators at ``buses`` into the context ``dss``; return it."""
    dss.Text.Command(f'compile "{master}"')
    for name in dss.RegControls.AllNames():
        dss.Text.Command(f"RegControl.{name}.enabled=no")
    for name in dss.CapControls.AllNames():
        dss.Text.Command(f"CapControl.{name}.enabled=no")
    dss.Text.Command("set controlmode=static")
    dss.Text.Command("set maxcontroliter=100")
    dss.Solution.MaxIterations(100)
    dss.Solution.Convergence(1e-6)
    for bus in buses:
        dss.Circuit.SetActiveBus(bus)
        kv = dss.Bus.kVBase() * 3**0.5
        dss.Text.Command(f"New Generator.g{bus} bus1={bus} phases=3 kV={kv} kW=0 kvar=0 model=1")
    return dss
