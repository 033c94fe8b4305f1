"""What a terminal shows of a command's standard error: each line as its last carriage
return left it (a progress bar that erases itself with ``\\r`` shows nothing)."""


def terminal_lines(text):
    """The non-blank lines of ``text`` as a terminal shows them."""
    shown = (line.rsplit("\r", 1)[-1].rstrip() for line in text.split("\n"))
    return [line for line in shown if line]
