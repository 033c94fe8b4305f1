"""mba: the Modular Behavioral Agent of Hwang, Lo and Liu (IEEE TIM 2009).

Subpackages
-----------
decoder   the ARM decoder's contract: parameters, register map, bit-exact golden model
hdl       Amaranth RTL of the ARM decoder (Fig. 4), Verilog generation, FPGA platform
firmware  what ran on the MicroBlaze: driver, critic, actor, templates, modules
sim       the pymunk robot world, scenarios, closed loop, metrics and plots
"""

__version__ = "0.1.0"
