"""Memory unit (Fig. 4): the neuron table in L banks of synchronous-read memory.

Neuron j lives in bank j mod L at address j div L. Each bank is an
``amaranth.lib.memory.Memory`` with two synchronous read/write port pairs (a read port
and a write port on one address), so synthesis maps it to dual-port block RAM
(RAMB16_S36_S36 on Virtex-II, DP16KD on ECP5).

Collisions: the banks carry yosys's ``no_rw_check``: a read of an address that either
port writes in the same cycle may return anything. Block RAMs differ there (the ECP5's
DP16KD leaves a cross-port collision undefined, so without the attribute yosys finds
no mapping for Amaranth's read-old-data ports); the decoder never uses such a read,
which :class:`hdl.formal.collisions.CollisionProperties` checks to a bounded depth by
running the decoder beside one whose colliding reads return arbitrary values
(``collision_probe``; docs/verification.md).
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..contract.params import PR_BITS, READ_LATENCY, DecoderParams

__all__ = ["NeuronLayout", "NeuronMemory", "BLOCK_RAM_FROM", "check_params",
           "neuron_index", "neuron_place"]

#: Tables of at least this many neurons are marked for block RAM (``ram_style``).
BLOCK_RAM_FROM = 128


class NeuronLayout(data.StructLayout):
    """One neuron's memory word, LSB first: centre, threshold, Pr, valid."""

    def __init__(self, params):
        super().__init__({
            "c": data.ArrayLayout(unsigned(params.cw), params.dims),
            "t": unsigned(params.tw),
            "pr": unsigned(PR_BITS),
            "valid": unsigned(1),
        })


def check_params(params):
    """``params``, a DecoderParams (TypeError otherwise): a decoder block's shape."""
    if not isinstance(params, DecoderParams):
        raise TypeError(f"params must be a DecoderParams, not {params!r}")
    return params


def neuron_index(params, addr, lane):
    """Neuron j = addr * L + lane of a bank address and a lane (a value of at least
    ``params.lane_bits`` bits), ``params.index_bits`` wide."""
    ib, lb = params.index_bits, params.lane_bits
    return addr[:ib] if lb == 0 else Cat(lane[:lb], addr)[:ib]


def neuron_place(params, j):
    """(address, lane) of neuron j: j div L and j mod L (the lane a 1-bit zero when
    L = 1)."""
    lb = params.lane_bits
    return j >> lb, (j[:lb] if lb else C(0, 1))


class NeuronMemory(wiring.Component):
    """The neuron table: per bank, a block RAM with two read/write ports.

    Port A reads for the neuron unit (SCAN, UPDATE) and writes the bus's table commit;
    port B writes for the neuron unit (CLEAR, DECIDE, UPDATE) and reads the bus's table
    load. Neither port's write data needs a multiplexer: each port has one writer.

    Parameters
    ----------
    params : DecoderParams
    collision_probe : Signal(1), optional
        For formal harnesses only: every read that follows a collision (its address
        written by either port in the read's cycle) returns an arbitrary value
        (``AnySeq``), as ``no_rw_check`` allows, and the probe is high in the cycle
        that value is out.
    read_gate : bool
        Add ``rd_gate``: port A's read data is zero ``READ_LATENCY`` cycles after one
        with ``rd_gate`` low (the block RAM's output reset, SSR on a RAMB16), so that the
        read data of several memories can be ORed instead of multiplexed.

    Attributes
    ----------
    rd_addr : In array, one per bank
        Port A's address.
    rd_data : Out(NeuronLayout) array
        Port A: the word at ``rd_addr`` of ``READ_LATENCY`` (2) cycles before: the block
        RAM's read, then a register that keeps the block RAM's clock-to-output (6 ns
        on an ECP5) out of the datapath behind it.
    a_wr_data, a_wr_en : In arrays
        Port A's write (at ``rd_addr``).
    wr_addr, wr_data, wr_en : In arrays, one per bank
        Port B's address and write.
    b_rd_data : Out(NeuronLayout) array
        Port B: the word at ``wr_addr`` of the previous cycle.
    rd_gate : In(1), with ``read_gate``
    """

    def __init__(self, params, *, read_gate=False, collision_probe=None):
        check_params(params)
        if not isinstance(read_gate, bool):
            raise TypeError(f"read_gate must be True or False, not {read_gate!r}")
        if collision_probe is not None and not (isinstance(collision_probe, Signal)
                                                and len(collision_probe) == 1):
            raise TypeError(f"collision_probe must be a 1-bit Signal or None, not "
                            f"{collision_probe!r}")
        self.params = params
        self.read_gate = read_gate
        self.collision_probe = collision_probe
        layout = NeuronLayout(params)
        aw = max(1, (params.depth - 1).bit_length())
        extra = {"rd_gate": In(1)} if read_gate else {}
        super().__init__({**extra,
            "rd_addr": In(aw).array(params.lanes),
            "rd_data": Out(layout).array(params.lanes),
            "a_wr_data": In(layout).array(params.lanes),
            "a_wr_en": In(1).array(params.lanes),
            "wr_addr": In(aw).array(params.lanes),
            "wr_data": In(layout).array(params.lanes),
            "wr_en": In(1).array(params.lanes),
            "b_rd_data": Out(layout).array(params.lanes),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        # From N = 128 on, the table goes into block RAM whatever the bank depth (a
        # synthesis tool would put 16-word banks into LUT RAM); smaller tables are left
        # to the tool.
        attrs = {"no_rw_check": 1}
        if p.neurons >= BLOCK_RAM_FROM:
            attrs["ram_style"] = "block"
        probe = self.collision_probe
        hits = []
        for b in range(p.lanes):
            mem = Memory(shape=NeuronLayout(p), depth=p.depth, init=[], attrs=attrs)
            m.submodules[f"bank{b}"] = mem
            wr_a = mem.write_port()
            rd_b, wr_b = mem.read_port(), mem.write_port()
            # (the formal harnesses' arbitrary value after a collision: _colliding)
            a_hit, b_hit = self._colliding(m, b, hits)
            if self.read_gate:
                # An asynchronous read and an output register with a synchronous reset:
                # synthesis folds both into the block RAM's port (output reset SSR).
                rd_a = mem.read_port(domain="comb")
                q = Signal(NeuronLayout(p), name=f"bank{b}_a_q")
                m.d.sync += q.eq(Mux(self.rd_gate, _arbitrary_if(a_hit, rd_a.data), 0))
            else:
                rd_a = mem.read_port()
                q = _arbitrary_if(a_hit, rd_a.data)
            assert READ_LATENCY == 2
            out = Signal(NeuronLayout(p), name=f"bank{b}_a_data")
            m.d.sync += out.eq(q)
            m.d.comb += self.rd_data[b].eq(out)
            m.d.comb += [
                rd_a.addr.eq(self.rd_addr[b]), wr_a.addr.eq(self.rd_addr[b]),
                wr_a.data.eq(self.a_wr_data[b]), wr_a.en.eq(self.a_wr_en[b]),
                rd_b.addr.eq(self.wr_addr[b]), wr_b.addr.eq(self.wr_addr[b]),
                self.b_rd_data[b].eq(_arbitrary_if(b_hit, rd_b.data)),
                wr_b.data.eq(self.wr_data[b]), wr_b.en.eq(self.wr_en[b]),
            ]
        if probe is not None:
            m.d.comb += probe.eq(Cat(hits).any())
        return m

    def _colliding(self, m, b, hits):
        """With ``collision_probe``: bank ``b``'s collisions as (port A, port B), each
        high when that port's read data is arbitrary under ``no_rw_check`` (registered:
        the read data of a collision's cycle, in the next; for the gated port A, the
        collision itself, as its register loads the read); else (None, None). Each port
        writes at its own read address, so it collides with its own write too."""
        if self.collision_probe is None:
            return None, None
        same = self.rd_addr[b] == self.wr_addr[b]
        a_now = self.a_wr_en[b] | (self.wr_en[b] & same)
        b_now = self.wr_en[b] | (self.a_wr_en[b] & same)
        a_hit, b_hit = Signal(name=f"bank{b}_a_hit"), Signal(name=f"bank{b}_b_hit")
        # port A's arbitrary value reaches rd_data through the read register
        a_out = Signal(name=f"bank{b}_a_out")
        m.d.sync += [a_hit.eq(a_now), b_hit.eq(b_now), a_out.eq(a_hit)]
        hits.extend([a_out, b_hit])
        return (a_now if self.read_gate else a_hit), b_hit


def _arbitrary_if(hit, value):
    """``value``, or an arbitrary one (``AnySeq``) where ``hit``; ``value`` if no hit."""
    if hit is None:
        return value
    from amaranth.hdl._ast import AnySeq
    value = Value.cast(value)
    return Mux(hit, AnySeq(len(value)), value)
