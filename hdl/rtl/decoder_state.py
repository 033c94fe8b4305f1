"""Decoder state: everything of one ARM decoder that outlives a decode.

The register file (:class:`~.registers.RegisterFile`: every register of
``docs/arm-decoder.md``, section 8, behind the internal register bus), the neuron
memory, the LFSR (:class:`~.pruning.Pruning`), the bus's table access and the
high-water mark H (:class:`~.table_port.TablePort`), the results (STATUS, RESULT,
EVENTS, CYCLES, DECODES), the ACTIVE list (:class:`~.active_list.ActiveList`) and the
request for the engine (:class:`~.engine_request.EngineRequest`). A decode is run by a
:class:`~.decode_engine.DecodeEngine` through the decoder's ``engine`` port: one engine
of its own (:class:`~.decoder.DecoderCore`), or one engine that several decoders share
(:class:`~.engine_selector.EngineSelector`).

Sharing (``shared=True``): the decoder asks for the engine (``req_start``,
``req_clear``) and waits, BUSY, until ``grant``; ``sel`` (registered) says the engine is
its own, and the decoder applies the engine's strobes only then. Every value it
hands to the engine is zero while ``sel`` is low, so that the selector ORs the
decoders' values instead of multiplexing them: the neuron memory's read data by the
block RAM's output reset, the registers and the pruning decision by AND gates
(synthesis folds them into the OR: a one-hot AND-OR). Copies of the registers taken at
``grant`` instead of the gates were measured and cost more (5,677 against 5,573 LUTs
for INPUT alone; 5,573 against 5,067 for all).
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.lfsr import lfsr_seed
from ..contract.params import INDEX_NONE, DecoderParams, LearningParams
from ..contract.regmap import register_map
from .active_list import ActiveList
from .bus import RegisterBusSignature
from .decode_engine import EngineSignature, cycle_bits
from .engine_request import EngineRequest
from .memory import NeuronMemory
from .pruning import Pruning
from .registers import ADDR_WIDTH, RegisterFile
from .table_port import TablePort

__all__ = ["DecoderState", "ADDR_WIDTH", "check_params", "core_members"]


def check_params(params, learning):
    """``(params, learning)`` with their defaults, or TypeError."""
    if params is None:
        params = DecoderParams()
    if not isinstance(params, DecoderParams):
        raise TypeError(f"params must be a DecoderParams, not {params!r}")
    if learning is not None and not isinstance(learning, LearningParams):
        raise TypeError(f"learning must be a LearningParams, not {learning!r}")
    return params, learning or LearningParams()


def core_members():
    """A decoder's ports towards the CPU's side: the internal register bus, START (the
    coprocessor's START register), irq and busy. :class:`~.decoder.DecoderCore` has
    these; :class:`DecoderState` has them and its side of the decode engine."""
    return {
        "bus": In(RegisterBusSignature(ADDR_WIDTH)),
        "start": In(1),
        "irq": Out(1),
        "busy": Out(1),
    }


class DecoderState(wiring.Component):
    """One ARM decoder's registers, memory and results, behind the internal register bus
    (its timing: :class:`~.registers.RegisterFile`).

    Parameters
    ----------
    params : DecoderParams
    learning : LearningParams, optional
    shared : bool
        The engine serves other decoders too (see the module's docstring).
    collision_probe : Signal(2), optional
        Formal harnesses only (:class:`~.memory.NeuronMemory`).

    Attributes
    ----------
    bus : In(RegisterBusSignature(12))
    start : In(1)
        Start a decode, as CTRL.START does (ignored while busy); the coprocessor's
        START register drives it. Not while a request of ``bus`` is in progress (the
        coprocessor's one bus guarantees that: START is a request of its own).
    irq : Out(1)
    busy : Out(1)
        STATUS.BUSY (:class:`~.engine_request.EngineRequest`).
    engine : In(EngineSignature(params))
    req_start, req_clear, grant : Out(1), Out(1), In(1)
        The request for the engine and (``shared`` only) its grant.
    sel : In(1)
        The engine is this decoder's (registered; ``shared`` only).
    """

    def __init__(self, params=None, *, learning=None, shared=False, collision_probe=None):
        self.params, self.learning = check_params(params, learning)
        if not isinstance(shared, bool):
            raise TypeError(f"shared must be True or False, not {shared!r}")
        self.shared = shared
        self.collision_probe = collision_probe
        self.regmap = register_map(self.params)
        #: BUSY and the request for the engine (the formal harnesses watch its ports)
        self.request = EngineRequest(shared=shared)
        super().__init__({
            **core_members(),
            "engine": In(EngineSignature(self.params)),
            "req_start": Out(1),
            "req_clear": Out(1),
            "grant": In(1),
            "sel": In(1, init=1),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        eng = self.engine
        reset = self.learning.registers(p)
        m.submodules.memory = mem = NeuronMemory(p, read_gate=self.shared,
                                                 collision_probe=self.collision_probe)
        m.submodules.pruning = pruning = Pruning(reset=lfsr_seed(reset["LFSR"]))
        m.submodules.registers = regs = RegisterFile(self.regmap, init=_reset_words(
            self.regmap, reset))
        m.submodules.request = req = self.request
        m.submodules.table = table = TablePort(p)
        m.submodules.active = active = ActiveList(p)
        wiring.connect(m, wiring.flipped(self.bus), regs.bus)
        for name in TablePort.registers(p):
            wiring.connect(m, getattr(regs, name), getattr(table, name))
        wiring.connect(m, regs.ACTIVE, active.active)
        mine = req.serving
        m.d.comb += [
            regs.busy.eq(req.busy), self.busy.eq(req.busy), table.load.eq(regs.load),
            req.write_start.eq((regs.CTRL.START.stb & ~regs.CTRL.CLEAR.stb)
                               | (getattr(regs, f"INPUT{p.input_words - 1}").w_stb
                                  & regs.CTRL.AUTOSTART.data)),
            req.write_clear.eq(regs.CTRL.CLEAR.stb), req.start.eq(self.start),
            req.grant.eq(self.grant), req.ends.eq(eng.ends),
            self.req_start.eq(req.req_start), self.req_clear.eq(req.req_clear),
            regs.T_INI.VALUE.set.eq(eng.t_ini_we & mine),
            regs.T_INI.VALUE.set_data.eq(eng.t_ini_new),
            pruning.seed_en.eq(regs.LFSR.STATE.w_stb), pruning.seed.eq(regs.LFSR.STATE.w_data),
            regs.LFSR.STATE.r_data.eq(pruning.state),
            pruning.step.eq(eng.prune_step & mine), pruning.candidate_pr.eq(eng.cand_pr),
            table.serving.eq(mine), table.clearing.eq(eng.clearing),
            table.rows_we.eq(eng.rows_we), table.rows_new.eq(eng.rows_new),
            active.serving.eq(mine), active.append.eq(eng.append),
            active.append_idx.eq(eng.append_idx), active.out_count.eq(eng.out_count),
        ]
        self._results(m, regs, req, active)
        self._to_engine(m, regs, pruning, table)
        self._memory_ports(m, mem, table, mine)
        return m

    def _results(self, m, regs, req, active):
        """The results of the last decode (STATUS, RESULT, EVENTS, CYCLES), DECODES and
        irq, from the engine's strobes while it works for this decoder."""
        p, eng, ib, mine = self.params, self.engine, self.params.index_bits, req.serving
        done = Signal()
        cycles = Signal(cycle_bits(p))
        decodes = Signal(32)
        count = Signal(ib + 1)
        created = Signal()
        created_idx = Signal(ib)
        pruned = Signal()
        pruned_idx = Signal(ib)
        full = Signal()
        used = Signal(ib + 1)
        with m.If(req.asked):
            m.d.sync += done.eq(0)
        with m.If(eng.norm & mine):
            m.d.sync += [done.eq(0), created.eq(0), pruned.eq(0), full.eq(0)]
        with m.If(eng.decide & mine):
            m.d.sync += [used.eq(eng.res_used), full.eq(eng.res_full),
                         pruned_idx.eq(eng.res_pruned_idx)]
            with m.If(eng.create):
                m.d.sync += [created.eq(1), created_idx.eq(eng.res_created_idx)]
        with m.If(eng.set_pruned & mine):
            m.d.sync += pruned.eq(1)
        # RESULT.COUNT follows this decoder's decodes only: a clear keeps it (a shared
        # engine's count is another decoder's then)
        with m.If(mine & ~eng.clearing):
            m.d.sync += count.eq(eng.count_next)
        with m.If(eng.finish & mine):
            m.d.sync += [done.eq(1), cycles.eq(eng.cycles), decodes.eq(decodes + 1)]
        for name, value in (("BUSY", req.busy), ("DONE", done), ("CREATED", created),
                            ("PRUNED", pruned), ("FULL", full), ("USED", used)):
            m.d.comb += getattr(regs.STATUS, name).r_data.eq(value)
        m.d.comb += [
            self.irq.eq(done & regs.CTRL.IRQ_EN.data), regs.RESULT.COUNT.r_data.eq(count),
            active.count.eq(count), regs.CYCLES.CYCLES.r_data.eq(cycles),
            regs.EVENTS.CREATED.r_data.eq(Mux(created, created_idx, INDEX_NONE)),
            regs.EVENTS.PRUNED.r_data.eq(Mux(pruned, pruned_idx, INDEX_NONE)),
            regs.DECODES.VALUE.r_data.eq(decodes),
        ]

    def _to_engine(self, m, regs, pruning, table):
        """Hand the registers, H and the pruning decision to the engine: as they are, or
        (shared) zero unless ``sel`` (the selector ORs the decoders' values; one-hot
        AND-OR, no mux tree)."""
        eng, n = self.engine, self.params.dims
        pairs = [(eng.raw[i], getattr(getattr(regs, f"INPUT{i // 2}"), ("LO", "HI")[i % 2]))
                 for i in range(n)]
        pairs += [(eng.offset[i], getattr(regs, f"NORM_OFFSET{i}").VALUE) for i in range(n)]
        pairs += [(eng.scale[i], getattr(regs, f"NORM_SCALE{i}").VALUE) for i in range(n)]
        pairs += [(eng.t_ini, regs.T_INI.VALUE), (eng.t_min, regs.T_MIN.VALUE),
                  (eng.pr_min, regs.PR_MIN.VALUE), (eng.alpha_shift, regs.RATES.ALPHA_SHIFT),
                  (eng.gamma_shift, regs.RATES.GAMMA_SHIFT),
                  (eng.eta_shift, regs.RATES.ETA_SHIFT), (eng.prune_at, regs.PRUNE_AT.VALUE)]
        values = [(port, field.data) for port, field in pairs]
        for port, value in values + [(eng.rows, table.high), (eng.prune, pruning.prune)]:
            m.d.comb += port.eq(Mux(self.sel, value, 0) if self.shared else value)

    def _memory_ports(self, m, mem, table, mine):
        """The neuron memory's ports: the engine's while it works for this decoder, the
        table port's otherwise. Port A: the engine's reads, the table commit; port B:
        the engine's writes (it writes only while busy), the table load."""
        eng = self.engine
        if self.shared:
            m.d.comb += mem.rd_gate.eq(self.sel)
        for l in range(self.params.lanes):
            m.d.comb += [
                mem.rd_addr[l].eq(Mux(mine, eng.rd_addr[l], table.rd_row)),
                mem.wr_addr[l].eq(Mux(mine, eng.wr_addr[l], table.wr_row)),
                mem.wr_data[l].eq(eng.wr_data[l]), mem.wr_en[l].eq(eng.wr_en[l] & mine),
                mem.wr_at_rd[l].eq(eng.wr_at_rd[l] & mine),
                mem.a_wr_data[l].eq(table.word), mem.a_wr_en[l].eq(table.a_wr_en[l]),
                eng.rd_data[l].eq(mem.rd_data[l]), table.load_data[l].eq(mem.b_rd_data[l]),
            ]


def _reset_words(regmap, reset):
    """The register file's reset words of the learning registers (``reset``:
    :meth:`~.params.LearningParams.registers`; the LFSR's is the pruning unit's)."""
    words = {name: reset[name] for name in ("T_INI", "T_MIN", "PR_MIN", "PRUNE_AT")}
    words["RATES"] = regmap["RATES"].pack(**{f.name: reset[f.name]
                                             for f in regmap["RATES"].fields})
    return words
