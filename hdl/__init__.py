"""The ARM decoder (paper Fig. 4) as Amaranth RTL, its contract and its FPGA flow.

Four layers, each importing only those below it (the ``hdl`` contracts in
``pyproject.toml``):

==============  ================================================================
``formal/``     property harnesses of the RTL and the SymbiYosys run that checks them
``flow/``       Verilog and its simulator rewrites, synthesis estimates, place and
                route, platforms and build plans, tool lookup, the ``hdl`` commands
``rtl/``        the circuits: one module per block of Fig. 4, the bus, the decoder,
                the coprocessor, the UART bridge and the board top
``contract/``   no Amaranth: parameters and number formats, the register map, the
                bit-exact golden model, file formats, the bridge's protocol
==============  ================================================================

``rtl`` imports neither ``flow`` nor ``formal``: a circuit does not know how it is
built or checked.
"""
