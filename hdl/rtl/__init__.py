"""The decoder's circuits, one module per block of Fig. 4 and the parts around them.

========================  ==========================================================
``normaliser.py``         normalisation unit (raw inputs to W-bit S)
``distance.py``           Manhattan-distance calculation unit (one per lane)
``centre_update.py``      weight (centre) update unit, eq. (1)
``threshold_update.py``   critical value / pruning-rate update unit, eqs. (2), (3), step 5
``pruning.py``            pruning-mechanism unit with its LFSR, step 5
``memory.py``             memory unit: the neuron table in L block-RAM banks
``scan.py``               the neuron unit's SCAN: match tests, trackers, active lists
``update_walk.py``        the neuron unit's UPDATE: the walk, the read, the write-back
``neuron_unit.py``        neuron unit: its stages wired, DECIDE, the memory ports
``control.py``            control unit: the decode FSM
``bus.py``                AXI4-Lite slave and the internal register bus
``registers.py``          ``RegisterFile``: the register map as a register file behind
                          the internal register bus (address decoding, access rules,
                          SLVERR), generated from ``hdl.contract.regmap``
``engine_request.py``     ``EngineRequest``: a decoder's request for its engine, BUSY
``table_port.py``         ``TablePort``: the TABLE_* registers' neuron, its load and
                          commit, the high-water mark H
``active_list.py``        ``ActiveList``: the active list behind the ACTIVE registers
``decoder_state.py``      ``DecoderState``: a decoder's registers, memory, LFSR, results
``decode_engine.py``      ``DecodeEngine``: control, normaliser, neuron unit, multipliers
``engine_selector.py``    ``EngineSelector``: one engine for several decoders of a shape
``decoder.py``            ``ArmDecoder``: all of the above (``DecoderCore``: a state and
                          its own engine behind the register bus, an AXI4-Lite slave
                          in front)
``coprocessor.py``        ``Coprocessor``: K decoders behind one AXI4-Lite port, one
                          engine per shape (``shared_engine``)
``uart.py``               8N1 receiver and transmitter
``bridge.py``             ``BridgeCore`` (serial frames to AXI4-Lite), ``UartBridge``
                          (it between the UART's halves) and ``BridgeTop`` (the
                          coprocessor behind it)
``board.py``              ``BoardTop`` on a platform's pins; on an ECP5 board
                          ``ECP5ClockReset`` (the PLL, ``BoardReset`` from its lock
                          and the user button's ``Debouncer``)
========================  ==========================================================

Every block imports only blocks below it and the contract (the ``hdl.rtl`` layers
contract in ``pyproject.toml``).
"""
