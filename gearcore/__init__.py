"""gearcore: W. Bartelmus's torsional gearbox model, solved fast.

A motor, a pinion, a wheel and a driven machine, joined by shafts and a mesh
whose stiffness varies tooth by tooth, with backlash, tooth errors, friction and
local faults.  See docs/model.md for the model and the paper it follows.

>>> import gearcore
>>> r = gearcore.simulate(scenario="steady", C_s=0.0)
>>> r.Kd.max()  # doctest: +SKIP
"""

from .model.modal import Modes, modes
from .model.params import GearboxParams, PRESETS, preset, presets
from .model.result import Result, SIGNALS, SIGNAL_UNITS
from .model.simulate import SimulationCancelled, SimulationError, simulate

__version__ = "0.1.0"

__all__ = [
    "GearboxParams", "PRESETS", "preset", "presets", "Modes", "modes", "Result", "SIGNALS",
    "SIGNAL_UNITS", "SimulationError", "SimulationCancelled", "simulate", "__version__",
]
