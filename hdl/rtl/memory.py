"""Memory unit (Fig. 4): the neuron table in L banks of synchronous-read memory.

Neuron j lives in bank j mod L at address j div L. Each bank is an
``amaranth.lib.memory.Memory`` with two read/write port pairs (a read port and a write
port on one address), so synthesis maps it to dual-port block RAM (RAMB16_S36_S36 on
Virtex-II, DP16KD on ECP5).

Collisions cannot reach a result, by construction: a read of an address that either
port writes in the same cycle returns zero (the port's output register is reset),
whatever the block RAM does there; port B's read is
zero whenever port A writes (the bus's table commit, never during a table load), so
that only port A's needs an address comparison, made once by the engine
(``wr_at_rd``). So the banks carry yosys's ``no_rw_check`` (the ECP5's DP16KD leaves
a cross-port collision undefined; without the attribute yosys finds no mapping for
Amaranth's read-old-data ports), and :class:`hdl.formal.collisions.CollisionProperties`
proves by k-induction that no port's output ever holds the word of an address written
in its read's cycle (``collision_probe``; docs/verification.md). The decoder never
needs such a read: the golden model knows nothing of collisions, and the RTL matches
it.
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
    collision_probe : Signal(2), optional
        For formal harnesses only, from the ports' own signals: bit 0 high in a cycle
        where a port's output register loads the word of an address that either port
        writes (never, :class:`~hdl.formal.collisions.CollisionProperties`), bit 1
        where the gate turns a read into zero (the harness's covers).
    read_gate : bool
        Add ``rd_gate``: port A's read data is zero ``READ_LATENCY`` cycles after one
        with ``rd_gate`` low (the same output reset), so that the read data of several
        memories can be ORed instead of multiplexed.

    Attributes
    ----------
    rd_addr : In array, one per bank
        Port A's address.
    rd_data : Out(NeuronLayout) array
        Port A: the word at ``rd_addr`` of ``READ_LATENCY`` (2) cycles before (zero if
        either port wrote that address then): the block RAM's read, then a register
        that keeps the block RAM's clock-to-output (6 ns on an ECP5) out of the
        datapath behind it.
    a_wr_data, a_wr_en : In arrays
        Port A's write (at ``rd_addr``).
    wr_addr, wr_data, wr_en : In arrays, one per bank
        Port B's address and write.
    wr_at_rd : In array, one per bank
        Port B writes the address port A reads (``wr_addr == rd_addr`` with ``wr_en``),
        from the writer, which compares the two addresses once for all the memories it
        serves.
    b_rd_data : Out(NeuronLayout) array
        Port B: the word at ``wr_addr`` of the previous cycle (zero if port B wrote it
        or port A wrote then).
    rd_gate : In(1), with ``read_gate``
    """

    def __init__(self, params, *, read_gate=False, collision_probe=None):
        check_params(params)
        if not isinstance(read_gate, bool):
            raise TypeError(f"read_gate must be True or False, not {read_gate!r}")
        if collision_probe is not None and not (isinstance(collision_probe, Signal)
                                                and len(collision_probe) == 2):
            raise TypeError(f"collision_probe must be a 2-bit Signal or None, not "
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
            "wr_at_rd": In(1).array(params.lanes),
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
        loaded, zeroed = [], []
        for b in range(p.lanes):
            mem = Memory(shape=NeuronLayout(p), depth=p.depth, init=[], attrs=attrs)
            m.submodules[f"bank{b}"] = mem
            # Asynchronous reads, each with an output register with a synchronous reset:
            # synthesis folds the register into the block RAM's read, and the reset
            # into its output reset where the mapping can (yosys's DP16KD mapping
            # cannot: that reset would block the port's write; the zero is fabric).
            rd_a, wr_a = mem.read_port(domain="comb"), mem.write_port()
            rd_b, wr_b = mem.read_port(domain="comb"), mem.write_port()
            m.d.comb += [
                rd_a.addr.eq(self.rd_addr[b]), wr_a.addr.eq(self.rd_addr[b]),
                wr_a.data.eq(self.a_wr_data[b]), wr_a.en.eq(self.a_wr_en[b]),
                rd_b.addr.eq(self.wr_addr[b]), wr_b.addr.eq(self.wr_addr[b]),
                wr_b.data.eq(self.wr_data[b]), wr_b.en.eq(self.wr_en[b]),
            ]
            # a port's word is loaded only where neither port writes its address (port
            # B's: where port A writes none)
            a_free = ~(self.a_wr_en[b] | self.wr_at_rd[b])
            b_free = ~(self.wr_en[b] | self.a_wr_en[b])
            a_load = Signal(name=f"bank{b}_a_load")
            b_load = Signal(name=f"bank{b}_b_load")
            gate = self.rd_gate if self.read_gate else 1
            m.d.comb += [a_load.eq(a_free & gate), b_load.eq(b_free)]
            q_a = Signal(NeuronLayout(p), name=f"bank{b}_a_q")
            q_b = Signal(NeuronLayout(p), name=f"bank{b}_b_q")
            m.d.sync += [q_a.eq(Mux(a_load, rd_a.data, 0)), q_b.eq(Mux(b_load, rd_b.data, 0))]
            assert READ_LATENCY == 2
            out = Signal(NeuronLayout(p), name=f"bank{b}_a_data")
            m.d.sync += out.eq(q_a)
            m.d.comb += [self.rd_data[b].eq(out), self.b_rd_data[b].eq(q_b)]
            if self.collision_probe is not None:
                hits = (_written(rd_a, wr_a, wr_b), _written(rd_b, wr_a, wr_b))
                loaded += [a_load & hits[0], b_load & hits[1]]
                zeroed += [~a_free & gate, ~b_free]
        if self.collision_probe is not None:
            m.d.comb += self.collision_probe.eq(Cat(Cat(loaded).any(), Cat(zeroed).any()))
        return m


def _written(rd, *writes):
    """High where one of the write ports ``writes`` writes the address ``rd`` reads."""
    return Cat(w.en & (w.addr == rd.addr) for w in writes).any()
