// RAMB16_S36_S36, the Virtex-II's 18-Kbit dual-port block RAM in its 512 x 36
// configuration on both ports, for simulating the netlists synth_xilinx -family xc2v
// writes: yosys ships the cell as a black box only (cells_xtra.v). A behavioural model
// after the Virtex-II Platform FPGA User Guide (UG002, "Block SelectRAM Memory"):
// each port 32 data and 4 parity bits a word, rising edge, EN gating the port, SSR
// setting its output latch to SRVAL at the edge (over a read; a write still happens),
// INIT the output latch at configuration, INIT_xx / INITP_xx the contents. WRITE_MODE
// per port: WRITE_FIRST (a write's word appears on the port's output), READ_FIRST (the
// old word), NO_CHANGE (the output keeps its value); anything else stops with $fatal.
//
// Collisions, undefined on the device: a port that reads a word the other port writes at
// the same edge gets all-X; both ports writing one word leave it all-X. So a netlist
// that uses a collided read shows X where the golden model has a value. A collided
// read under Verilator, which has no X, is the old word inverted.
module RAMB16_S36_S36 (
  output [31:0] DOA, output [3:0] DOPA,
  input [8:0] ADDRA, input [31:0] DIA, input [3:0] DIPA,
  input ENA, CLKA, WEA, SSRA,
  output [31:0] DOB, output [3:0] DOPB,
  input [8:0] ADDRB, input [31:0] DIB, input [3:0] DIPB,
  input ENB, CLKB, WEB, SSRB
);
  parameter [35:0] INIT_A = 36'h0, INIT_B = 36'h0;
  parameter [35:0] SRVAL_A = 36'h0, SRVAL_B = 36'h0;
  parameter WRITE_MODE_A = "WRITE_FIRST";
  parameter WRITE_MODE_B = "WRITE_FIRST";
  parameter SIM_COLLISION_CHECK = "ALL";
  parameter [255:0] INIT_00 = 0, INIT_01 = 0, INIT_02 = 0, INIT_03 = 0, INIT_04 = 0, INIT_05 = 0,
    INIT_06 = 0, INIT_07 = 0, INIT_08 = 0, INIT_09 = 0, INIT_0A = 0, INIT_0B = 0,
    INIT_0C = 0, INIT_0D = 0, INIT_0E = 0, INIT_0F = 0, INIT_10 = 0, INIT_11 = 0,
    INIT_12 = 0, INIT_13 = 0, INIT_14 = 0, INIT_15 = 0, INIT_16 = 0, INIT_17 = 0,
    INIT_18 = 0, INIT_19 = 0, INIT_1A = 0, INIT_1B = 0, INIT_1C = 0, INIT_1D = 0,
    INIT_1E = 0, INIT_1F = 0, INIT_20 = 0, INIT_21 = 0, INIT_22 = 0, INIT_23 = 0,
    INIT_24 = 0, INIT_25 = 0, INIT_26 = 0, INIT_27 = 0, INIT_28 = 0, INIT_29 = 0,
    INIT_2A = 0, INIT_2B = 0, INIT_2C = 0, INIT_2D = 0, INIT_2E = 0, INIT_2F = 0,
    INIT_30 = 0, INIT_31 = 0, INIT_32 = 0, INIT_33 = 0, INIT_34 = 0, INIT_35 = 0,
    INIT_36 = 0, INIT_37 = 0, INIT_38 = 0, INIT_39 = 0, INIT_3A = 0, INIT_3B = 0,
    INIT_3C = 0, INIT_3D = 0, INIT_3E = 0, INIT_3F = 0;
  parameter [255:0] INITP_00 = 0, INITP_01 = 0, INITP_02 = 0, INITP_03 = 0, INITP_04 = 0, INITP_05 = 0, INITP_06 = 0, INITP_07 = 0;

  localparam [16383:0] DATA_INIT = {INIT_3F, INIT_3E, INIT_3D, INIT_3C, INIT_3B, INIT_3A, INIT_39, INIT_38, INIT_37, INIT_36, INIT_35, INIT_34, INIT_33, INIT_32, INIT_31, INIT_30, INIT_2F, INIT_2E, INIT_2D, INIT_2C, INIT_2B, INIT_2A, INIT_29, INIT_28, INIT_27, INIT_26, INIT_25, INIT_24, INIT_23, INIT_22, INIT_21, INIT_20, INIT_1F, INIT_1E, INIT_1D, INIT_1C, INIT_1B, INIT_1A, INIT_19, INIT_18, INIT_17, INIT_16, INIT_15, INIT_14, INIT_13, INIT_12, INIT_11, INIT_10, INIT_0F, INIT_0E, INIT_0D, INIT_0C, INIT_0B, INIT_0A, INIT_09, INIT_08, INIT_07, INIT_06, INIT_05, INIT_04, INIT_03, INIT_02, INIT_01, INIT_00};
  localparam [2047:0] PARITY_INIT = {INITP_07, INITP_06, INITP_05, INITP_04, INITP_03, INITP_02, INITP_01, INITP_00};

  reg [35:0] mem [0:511];
  reg [35:0] qa = INIT_A, qb = INIT_B;
  integer i;

  initial begin
    if (WRITE_MODE_A != "WRITE_FIRST" && WRITE_MODE_A != "READ_FIRST"
        && WRITE_MODE_A != "NO_CHANGE" || WRITE_MODE_B != "WRITE_FIRST"
        && WRITE_MODE_B != "READ_FIRST" && WRITE_MODE_B != "NO_CHANGE")
      $fatal(1, "RAMB16_S36_S36 %m: WRITE_MODE_A %0s, WRITE_MODE_B %0s not modelled",
             WRITE_MODE_A, WRITE_MODE_B);
    for (i = 0; i < 512; i = i + 1)
      mem[i] = {PARITY_INIT[4 * i +: 4], DATA_INIT[32 * i +: 32]};
  end

`ifdef VERILATOR
  function [35:0] collided(input [35:0] old);
    collided = ~old;
  endfunction
`else
  function [35:0] collided(input [35:0] old);
    collided = 36'bx;
  endfunction
`endif

  always @(posedge CLKB)
    if (CLKA !== 1'b1)
      $fatal(1, "RAMB16_S36_S36 %m: the two ports on different clocks are not modelled");

  wire write_a = ENA & WEA, write_b = ENB & WEB;
  wire same = ADDRA == ADDRB;

  // one process for both ports, so that each sees the other's write at this edge
  always @(posedge CLKA) begin : ports
    reg [35:0] old_a, old_b;
    old_a = mem[ADDRA];
    old_b = mem[ADDRB];
    if (ENA) begin
      if (SSRA) qa <= SRVAL_A;
      else if (write_b && same) qa <= collided(old_a);
      else if (!WEA || WRITE_MODE_A == "READ_FIRST") qa <= old_a;
      else if (WRITE_MODE_A == "WRITE_FIRST") qa <= {DIPA, DIA};
    end
    if (ENB) begin
      if (SSRB) qb <= SRVAL_B;
      else if (write_a && same) qb <= collided(old_b);
      else if (!WEB || WRITE_MODE_B == "READ_FIRST") qb <= old_b;
      else if (WRITE_MODE_B == "WRITE_FIRST") qb <= {DIPB, DIB};
    end
    if (write_a && write_b && same) mem[ADDRA] <= collided(old_a);
    else begin
      if (write_a) mem[ADDRA] <= {DIPA, DIA};
      if (write_b) mem[ADDRB] <= {DIPB, DIB};
    end
  end

  assign {DOPA, DOA} = qa;
  assign {DOPB, DOB} = qb;
endmodule
