"""Amaranth RTL of the ARM decoder (paper Fig. 4) and its FPGA targets.

One file per block of Fig. 4:

========================  ==========================================================
``normaliser.py``         normalisation unit (raw inputs to W-bit S)
``distance.py``           Manhattan-distance calculation unit (one per lane)
``centre_update.py``      weight (centre) update unit, eq. (1)
``threshold_update.py``   critical value / pruning-rate update unit, eqs. (2), (3), step 5
``pruning.py``            pruning-mechanism unit with its LFSR, step 5
``memory.py``             memory unit: the neuron table in L block-RAM banks
``neuron_unit.py``        neuron unit: counter, lanes, trackers, update pass
``control.py``            control unit: the decode FSM
``bus.py``                parameter and input-vector registers behind AXI4-Lite
``decoder.py``            ``ArmDecoder``: all of the above (``DecoderCore`` behind the
                          register bus, an AXI4-Lite slave in front)
``coprocessor.py``        ``Coprocessor``: K decoders behind one AXI4-Lite port
``platform.py``           xc2v2000 platform, UART bridge board top, ISE build plan
``synth.py``              yosys estimate against the xc2v2000, LUT-level counter
========================  ==========================================================
"""
