"""The robot's world, the co-simulation, and the closed loop that joins them to the firmware.

Floors, top down (one control step goes down them and never comes back; the
import-linter contracts in ``pyproject.toml`` check it):

==============================  =======================================================
``sim.cli``                     the one ``mba`` command (``sim.schema_cli``: ``mba schema``)
``sim.evaluate``, ``sim.sweep``  the evaluation protocol; sweeps and their reports
``sim.run``, ``sim.train``      one closed-loop run on any backend; training
``sim.maps``, ``sim.reference``  generated maps checked feasible; the reference policy
``sim.cosim``                   decoder backends, the cocotb runner and testbench, the
                                closed-loop, decode and evaluation-episodes jobs
``sim.loop``                    one episode: the world's step, the firmware's step
``sim.world``                   the pymunk car, eight URFs, scenarios, metrics, plots,
                                gym environment (knows no firmware, no hardware, no
                                co-simulation)
==============================  =======================================================

Below ``sim`` are ``firmware`` (what ran on the MicroBlaze) and ``hdl`` (the ARM
decoder's RTL above its contract, ``hdl.contract``).
"""
