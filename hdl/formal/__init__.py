"""Formal properties of the RTL, as Amaranth ``Assert`` / ``Assume`` / ``Cover``, and
the SymbiYosys run that checks them (:func:`~.sby.check`).

Each harness is a :class:`wiring.Component` whose inputs are free: the solver may drive
them with any value in any cycle, except where an ``Assume`` says what the environment
promises. ``docs/verification.md`` lists the properties and their depths;
``tests/hdl/test_formal.py`` runs them.
"""

from .bridge import BridgeProperties
from .bus import AxiLiteSlaveProperties
from .collisions import CollisionProperties, CoprocessorCollisionProperties
from .decoder import BusyWriteProperties, DecoderProperties, ResetProperties
from .reset import BoardResetProperties
from .sby import SOLVERS, check, sby_available
from .uart import UartLoopbackProperties, UartRxGlitchProperties, UartTxProperties

__all__ = ["AxiLiteSlaveProperties", "DecoderProperties", "BusyWriteProperties",
           "ResetProperties", "CollisionProperties", "CoprocessorCollisionProperties",
           "UartTxProperties", "UartRxGlitchProperties", "UartLoopbackProperties",
           "BridgeProperties", "BoardResetProperties", "check", "sby_available", "SOLVERS"]
