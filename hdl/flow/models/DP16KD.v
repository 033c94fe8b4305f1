// DP16KD, the ECP5's 18-Kbit true dual-port block RAM, for simulating the netlists
// synth_ecp5 writes: yosys ships the cell as a black box only. A behavioural model of
// the configurations yosys's mapping (brams_map_16kd.v) produces, after Lattice's
// ECP5 memory usage guide (TN1264): both ports one clock, rising edge, DATA_WIDTH
// 1, 2, 4, 9 or 18 (the same on both ports), REGMODE NOREG (the read word in the
// output latch one edge after its address), RESETMODE SYNC or ASYNC, WRITEMODE
// NORMAL, WRITETHROUGH or READBEFOREWRITE, chip selects matching CSDECODE, INITVAL
// all zero. Anything else stops the simulation with $fatal.
//
// A port's word address is AD[13:k], k = log2 of the port's bit positions per word
// (4 at width 18, 3 at 9, 2 at 4, 1 at 2, 0 at 1); at width 18 AD[1:0] are the
// two 9-bit bytes' write enables, as yosys connects them. CE gates a port's clock;
// RST resets its output latch to zero (SYNC: at the edge, over CE; ASYNC: while high).
//
// Collisions, undefined on the device: a port that reads a word the other port
// writes at the same edge gets all-X; both ports writing one word leave it all-X.
// So a netlist that uses a collided read shows X where the golden model has a value.
// Under Verilator, which has no X, a collided read is the old word inverted, a wrong value
// that a lockstep with the golden model sees if the netlist uses it.
module DP16KD (
  input DIA17, DIA16, DIA15, DIA14, DIA13, DIA12, DIA11, DIA10, DIA9, DIA8, DIA7, DIA6, DIA5, DIA4, DIA3, DIA2, DIA1, DIA0,
  input ADA13, ADA12, ADA11, ADA10, ADA9, ADA8, ADA7, ADA6, ADA5, ADA4, ADA3, ADA2, ADA1, ADA0,
  input CEA, OCEA, CLKA, WEA, RSTA,
  input CSA2, CSA1, CSA0,
  output DOA17, DOA16, DOA15, DOA14, DOA13, DOA12, DOA11, DOA10, DOA9, DOA8, DOA7, DOA6, DOA5, DOA4, DOA3, DOA2, DOA1, DOA0,
  input DIB17, DIB16, DIB15, DIB14, DIB13, DIB12, DIB11, DIB10, DIB9, DIB8, DIB7, DIB6, DIB5, DIB4, DIB3, DIB2, DIB1, DIB0,
  input ADB13, ADB12, ADB11, ADB10, ADB9, ADB8, ADB7, ADB6, ADB5, ADB4, ADB3, ADB2, ADB1, ADB0,
  input CEB, OCEB, CLKB, WEB, RSTB,
  input CSB2, CSB1, CSB0,
  output DOB17, DOB16, DOB15, DOB14, DOB13, DOB12, DOB11, DOB10, DOB9, DOB8, DOB7, DOB6, DOB5, DOB4, DOB3, DOB2, DOB1, DOB0
);
  parameter DATA_WIDTH_A = 18;
  parameter DATA_WIDTH_B = 18;
  parameter REGMODE_A = "NOREG";
  parameter REGMODE_B = "NOREG";
  parameter RESETMODE = "SYNC";
  parameter ASYNC_RESET_RELEASE = "SYNC";
  parameter CSDECODE_A = "0b000";
  parameter CSDECODE_B = "0b000";
  parameter WRITEMODE_A = "NORMAL";
  parameter WRITEMODE_B = "NORMAL";
  parameter CLKAMUX = "CLKA";
  parameter CLKBMUX = "CLKB";
  parameter GSR = "ENABLED";
  parameter [319:0] INITVAL_00 = 0, INITVAL_01 = 0, INITVAL_02 = 0, INITVAL_03 = 0,
    INITVAL_04 = 0, INITVAL_05 = 0, INITVAL_06 = 0, INITVAL_07 = 0, INITVAL_08 = 0,
    INITVAL_09 = 0, INITVAL_0A = 0, INITVAL_0B = 0, INITVAL_0C = 0, INITVAL_0D = 0,
    INITVAL_0E = 0, INITVAL_0F = 0, INITVAL_10 = 0, INITVAL_11 = 0, INITVAL_12 = 0,
    INITVAL_13 = 0, INITVAL_14 = 0, INITVAL_15 = 0, INITVAL_16 = 0, INITVAL_17 = 0,
    INITVAL_18 = 0, INITVAL_19 = 0, INITVAL_1A = 0, INITVAL_1B = 0, INITVAL_1C = 0,
    INITVAL_1D = 0, INITVAL_1E = 0, INITVAL_1F = 0, INITVAL_20 = 0, INITVAL_21 = 0,
    INITVAL_22 = 0, INITVAL_23 = 0, INITVAL_24 = 0, INITVAL_25 = 0, INITVAL_26 = 0,
    INITVAL_27 = 0, INITVAL_28 = 0, INITVAL_29 = 0, INITVAL_2A = 0, INITVAL_2B = 0,
    INITVAL_2C = 0, INITVAL_2D = 0, INITVAL_2E = 0, INITVAL_2F = 0, INITVAL_30 = 0,
    INITVAL_31 = 0, INITVAL_32 = 0, INITVAL_33 = 0, INITVAL_34 = 0, INITVAL_35 = 0,
    INITVAL_36 = 0, INITVAL_37 = 0, INITVAL_38 = 0, INITVAL_39 = 0, INITVAL_3A = 0,
    INITVAL_3B = 0, INITVAL_3C = 0, INITVAL_3D = 0, INITVAL_3E = 0, INITVAL_3F = 0;

  localparam W = DATA_WIDTH_A;
  localparam K = W == 18 ? 4 : W == 9 ? 3 : W == 4 ? 2 : W == 2 ? 1 : 0;
  localparam WORDS = 16384 >> K;

  wire [17:0] dia = {DIA17, DIA16, DIA15, DIA14, DIA13, DIA12, DIA11, DIA10, DIA9, DIA8,
                     DIA7, DIA6, DIA5, DIA4, DIA3, DIA2, DIA1, DIA0};
  wire [17:0] dib = {DIB17, DIB16, DIB15, DIB14, DIB13, DIB12, DIB11, DIB10, DIB9, DIB8,
                     DIB7, DIB6, DIB5, DIB4, DIB3, DIB2, DIB1, DIB0};
  wire [13:0] ada = {ADA13, ADA12, ADA11, ADA10, ADA9, ADA8, ADA7, ADA6, ADA5, ADA4, ADA3,
                     ADA2, ADA1, ADA0};
  wire [13:0] adb = {ADB13, ADB12, ADB11, ADB10, ADB9, ADB8, ADB7, ADB6, ADB5, ADB4, ADB3,
                     ADB2, ADB1, ADB0};
  wire [13:0] word_a = ada >> K, word_b = adb >> K;
  // the bits of the word each port writes (at width 18, per 9-bit byte)
  wire [17:0] be_a = W == 18 ? {{9{ada[1]}}, {9{ada[0]}}} : {18{1'b1}};
  wire [17:0] be_b = W == 18 ? {{9{adb[1]}}, {9{adb[0]}}} : {18{1'b1}};
  wire [17:0] mask = (18'h1 << W) - 1;

  reg [17:0] mem [0:WORDS-1];
  reg [17:0] qa, qb;
  integer i;

  wire sel_a = {CSA2, CSA1, CSA0} == {CSDECODE_A[23:16] == "1", CSDECODE_A[15:8] == "1",
                                     CSDECODE_A[7:0] == "1"};
  wire sel_b = {CSB2, CSB1, CSB0} == {CSDECODE_B[23:16] == "1", CSDECODE_B[15:8] == "1",
                                     CSDECODE_B[7:0] == "1"};

  initial begin
    if (DATA_WIDTH_A != DATA_WIDTH_B || !(W == 18 || W == 9 || W == 4 || W == 2 || W == 1))
      $fatal(1, "DP16KD model: DATA_WIDTH_A %0d, DATA_WIDTH_B %0d not modelled",
             DATA_WIDTH_A, DATA_WIDTH_B);
    if (REGMODE_A != "NOREG" || REGMODE_B != "NOREG")
      $fatal(1, "DP16KD model: only REGMODE NOREG is modelled");
    if (CLKAMUX != "CLKA" || CLKBMUX != "CLKB")
      $fatal(1, "DP16KD model: only rising-edge clocks are modelled");
    if ({INITVAL_00, INITVAL_01, INITVAL_02, INITVAL_03, INITVAL_04, INITVAL_05, INITVAL_06,
         INITVAL_07, INITVAL_08, INITVAL_09, INITVAL_0A, INITVAL_0B, INITVAL_0C, INITVAL_0D,
         INITVAL_0E, INITVAL_0F, INITVAL_10, INITVAL_11, INITVAL_12, INITVAL_13, INITVAL_14,
         INITVAL_15, INITVAL_16, INITVAL_17, INITVAL_18, INITVAL_19, INITVAL_1A, INITVAL_1B,
         INITVAL_1C, INITVAL_1D, INITVAL_1E, INITVAL_1F, INITVAL_20, INITVAL_21, INITVAL_22,
         INITVAL_23, INITVAL_24, INITVAL_25, INITVAL_26, INITVAL_27, INITVAL_28, INITVAL_29,
         INITVAL_2A, INITVAL_2B, INITVAL_2C, INITVAL_2D, INITVAL_2E, INITVAL_2F, INITVAL_30,
         INITVAL_31, INITVAL_32, INITVAL_33, INITVAL_34, INITVAL_35, INITVAL_36, INITVAL_37,
         INITVAL_38, INITVAL_39, INITVAL_3A, INITVAL_3B, INITVAL_3C, INITVAL_3D, INITVAL_3E,
         INITVAL_3F} != 0)
      $fatal(1, "DP16KD model: only all-zero INITVAL is modelled");
    for (i = 0; i < WORDS; i = i + 1) mem[i] = 0;
    qa = 0;
    qb = 0;
  end

  wire acc_a = CEA & sel_a, acc_b = CEB & sel_b;
  wire wr_a = acc_a & WEA, wr_b = acc_b & WEB;
  wire same = word_a == word_b;

  // the word a port reads at this edge (before the writes land)
  function [17:0] read_of(input writes, input [8*15-1:0] mode, input [17:0] old,
                          input [17:0] din, input [17:0] be, input other_writes);
    if (other_writes)
`ifdef VERILATOR
      read_of = ~old;
`else
      read_of = {18{1'bx}};
`endif
    else if (!writes)
      read_of = old;
    else if (mode == "WRITETHROUGH")
      read_of = (din & be) | (old & ~be);
    else if (mode == "READBEFOREWRITE")
      read_of = old;
    else
      read_of = 18'hxxxxx;    // NORMAL: the latch keeps its word (set below)
  endfunction

  always @(posedge CLKA) begin
    if (CLKB !== CLKA)
      $fatal(1, "DP16KD model: both ports must run on one clock");
    if (RESETMODE == "SYNC" && RSTA)
      qa <= 0;
    else if (acc_a && !(wr_a && WRITEMODE_A == "NORMAL"))
      qa <= read_of(wr_a, WRITEMODE_A, mem[word_a], dia, be_a, wr_b && same) & mask;
    if (RESETMODE == "SYNC" && RSTB)
      qb <= 0;
    else if (acc_b && !(wr_b && WRITEMODE_B == "NORMAL"))
      qb <= read_of(wr_b, WRITEMODE_B, mem[word_b], dib, be_b, wr_a && same) & mask;
    if (wr_a && wr_b && same)
`ifdef VERILATOR
      mem[word_a] <= ~mem[word_a];
`else
      mem[word_a] <= {18{1'bx}};
`endif
    else begin
      if (wr_a) mem[word_a] <= (dia & be_a & mask) | (mem[word_a] & ~(be_a & mask));
      if (wr_b) mem[word_b] <= (dib & be_b & mask) | (mem[word_b] & ~(be_b & mask));
    end
  end

  wire [17:0] doa = RESETMODE == "ASYNC" && RSTA ? 18'h0 : qa;
  wire [17:0] dob = RESETMODE == "ASYNC" && RSTB ? 18'h0 : qb;
  assign {DOA17, DOA16, DOA15, DOA14, DOA13, DOA12, DOA11, DOA10, DOA9, DOA8, DOA7, DOA6,
          DOA5, DOA4, DOA3, DOA2, DOA1, DOA0} = doa;
  assign {DOB17, DOB16, DOB15, DOB14, DOB13, DOB12, DOB11, DOB10, DOB9, DOB8, DOB7, DOB6,
          DOB5, DOB4, DOB3, DOB2, DOB1, DOB0} = dob;
endmodule
