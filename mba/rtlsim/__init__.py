"""The generated Verilog in a real simulator (Icarus, Verilator) under cocotb.

``runner``     builds a decoder's Verilog for a simulator, one build directory per
               parameter set, and runs cocotb test modules on it (from pytest, the CLI
               or the soak)
``testbench``  the cocotb side: clock, reset, AXI4-Lite bus models, and a blocking bus
               adapter so that the firmware's (synchronous) driver runs unchanged
               against the RTL
"""
