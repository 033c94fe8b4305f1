"""The ARM decoder's contract: what the RTL, the golden model and the firmware agree on.

==================  ===========================================================
``params.py``       decoder shape (N, n, W, L, F_C), learning constants, number
                    formats (:class:`DecoderParams`, :class:`LearningParams`)
``regmap.py``       the one register map, and what a decode's result registers say
``model.py``        the bit- and cycle-exact golden model, a register-level bus slave
``lfsr.py``         the pruning mechanism's LFSR
``float_model.py``  the floating-point reading of the paper's equations
``options.py``      command-line options for a shape and learning constants
``errors.py``       :class:`MbaError`, the user-facing error
``fileio.py``       atomic file writes
==================  ===========================================================

It imports no Amaranth and nothing of the project above it (``import hdl.contract``
loads no ``amaranth`` module; a test and the import-linter contracts check it), so
the firmware includes it as firmware includes a register header. The behaviour is
specified in ``docs/arm-decoder.md``.
"""
