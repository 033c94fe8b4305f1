"""The co-simulation: the decoder on every backend, and the generated Verilog in a
real simulator (Icarus, Verilator) under cocotb.

======================  =======================================================
``backends``            decoder backends by name (the golden model, the RTL in
                        Amaranth's simulator) as register buses; ``make_agent``
``amaranth_backend``    the decoder in Amaranth's simulator as a register bus
``runner``              builds Verilog for a simulator (one build directory per
                        parameter set) and runs cocotb test modules on it
``testbench``           the cocotb side: clock, reset, AXI4-Lite bus models, the
                        blocking bus the firmware's synchronous driver runs on, the
                        byte stream on the board top's UART pins
``stream``              the decode stream's file formats (``mba decode``)
``decode_job``          a decode stream on any backend (cocotb ones in their process)
``closed_loop``         ``mba run`` on Icarus and Verilator: the loop inside cocotb,
                        on the AXI4-Lite port or over the board top's UART bridge
``board``               a simulated board on a pseudo-terminal, for ``mba run
                        --backend serial`` without a board
``cli``                 ``mba decode`` and ``mba demo``
======================  =======================================================

It sits above :mod:`sim.loop` (the closed loop it runs inside the simulator) and
below :mod:`sim.run` and :mod:`sim.train`.
"""
