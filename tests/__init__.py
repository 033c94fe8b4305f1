"""The test suites: pytest (``tests/``) and the cocotb testbenches (``cocotb_tests/``)."""
