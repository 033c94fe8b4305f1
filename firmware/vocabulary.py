"""What a declaration file may say: the input vocabulary, expressions, rule tables and
the paper's reward rules as named forms (:mod:`firmware.declaration` reads the file).

Quantities
----------
Every input, expected value, quantity and oracle of a declared module is an
*expression* over these names (``docs/agents.md`` has the table with units)::

    A B C D E F G H        the eight range finders, cm (660 = no echo)
    alpha                  goal angle in the vehicle frame, degrees, > 0 = goal on the left
    GD                     goal distance, cm
    phi                    front-wheel angle, degrees, > 0 = right
    LD SD                  the longest and the shortest reading of A..E, cm
    left_vacancy           B + vacancy_a A + vacancy_b H   (Sec. IV-C, eq. 15)
    right_vacancy          D + vacancy_a E + vacancy_b F
    longest_heading        heading of the longest / shortest of A..E, degrees, > 0 =
    shortest_heading         left (A 90, B 45, C 0, D -45, E -90); ties as in Table I
    clear_front            1 when there is no obstacle in front (C > clear_c and
                           B, D > clear_bd: Table I's last row), else 0
    expected               the module's own expected value (its ``expected``)
    rho1 rho2 clear_c clear_bd vacancy_a vacancy_b theta_tolerance eps_tolerance
    alpha_clip             the [senses] constants of the configuration

with numbers, ``+ - *``, comparisons, ``and or not``, ``X if COND else Y`` and the
functions ``min max abs clip(x, lo, hi) sign(x)``. Anything else (another name, ``/``,
an attribute, a call of something else) is an error when the file is read, naming the
module and the field. An expression is Python's syntax, checked node by node against
this whitelist and compiled once; it cannot reach anything but these names.

Rule tables
-----------
Table I as data: the row is the longest (``select = "longest"``) or shortest front
URF (ties to the one nearest straight ahead: C, then B, D, then A, E), its entry an
``angles`` value (a number or an expression), and ``clear`` (optional) the value
when there is no obstacle in front.

Reward rules
------------
``change`` (eqs. 12 and 15, Sec. IV)
    On a quantity q: ``r = 0`` while ``|q(t)| < tolerance`` (default
    ``theta_tolerance``), else ``r = -u(|q(t)| - |q(t-1)|)``; it judges what the
    action did (``judges = "outcome"``).
``expected_output`` (eqs. 17-20, Sec. V)
    On eps = |E[Y] - y| with E[Y] the module's ``expected``: ``r = 0`` while
    ``eps < tolerance`` (default ``eps_tolerance``), else ``r = -u(eps(t) -
    eps(t-1))``; it judges the choice itself (``judges = "choice"``).
"""

from __future__ import annotations

import ast
import math

from hdl.contract.errors import MbaError
from .actor import sign
from .template import step_reward

__all__ = ["NAMES", "FUNCTIONS", "SENSES_NAMES", "Expression", "RuleTable", "URF_HEADINGS",
           "REWARD_RULES", "TIE_ORDER", "change_reward", "expected_output_reward",
           "steer_oracle", "STEER_DEADBAND"]

#: Headings of the front URFs A..E, degrees, > 0 = left (sim/world/sensors.py's layout).
URF_HEADINGS = (90.0, 45.0, 0.0, -45.0, -90.0)
#: Front URF indices in the tie-break order: nearest straight ahead first, left first.
TIE_ORDER = (2, 1, 3, 0, 4)
#: The oracle of a steering module counts |expected - phi| below this as "no
#: preference" (1.5 of the wheel's 5-degree steps).
STEER_DEADBAND = 7.5

#: The [senses] constants an expression may name.
SENSES_NAMES = ("rho1", "rho2", "clear_c", "clear_bd", "vacancy_a", "vacancy_b",
                "theta_tolerance", "eps_tolerance", "alpha_clip")


def _longest(r):
    return max(TIE_ORDER, key=lambda k: (r[k], -TIE_ORDER.index(k)))


def _shortest(r):
    return min(TIE_ORDER, key=lambda k: (r[k], TIE_ORDER.index(k)))


def _clear_front(s, senses):
    r = s.readings
    return r[2] > senses.clear_c and r[1] > senses.clear_bd and r[3] > senses.clear_bd


# name -> value of (sensation, senses); written as the paper's five were coded, so a
# declared module computes bit for bit what they did.
_SENSED = {
    **{u: lambda s, senses, k=k: s.readings[k] for k, u in enumerate("ABCDEFGH")},
    "alpha": lambda s, senses: s.alpha,
    "GD": lambda s, senses: s.goal_distance,
    "phi": lambda s, senses: s.phi,
    "LD": lambda s, senses: max(s.readings[:5]),
    "SD": lambda s, senses: min(s.readings[:5]),
    "left_vacancy": lambda s, senses: (s.readings[1] + senses.vacancy_a * s.readings[0]
                                       + senses.vacancy_b * s.readings[7]),
    "right_vacancy": lambda s, senses: (s.readings[3] + senses.vacancy_a * s.readings[4]
                                        + senses.vacancy_b * s.readings[5]),
    "longest_heading": lambda s, senses: URF_HEADINGS[_longest(s.readings)],
    "shortest_heading": lambda s, senses: URF_HEADINGS[_shortest(s.readings)],
    "clear_front": lambda s, senses: 1.0 if _clear_front(s, senses) else 0.0,
}
for _n in SENSES_NAMES:
    _SENSED[_n] = (lambda n: lambda s, senses: getattr(senses, n))(_n)

#: Every name an expression may use (``expected`` only where the module has one).
NAMES = tuple(_SENSED) + ("expected",)


def _clip(x, lo, hi):
    return max(lo, min(hi, x))


#: The functions an expression may call, with their argument counts.
FUNCTIONS = {"min": (min, (2, None)), "max": (max, (2, None)), "abs": (abs, (1, 1)),
             "clip": (_clip, (3, 3)), "sign": (sign, (1, 1))}

#: What an expression's code sees besides its names: the functions, no builtins.
_GLOBALS = {"__builtins__": {}, **{k: f for k, (f, _) in FUNCTIONS.items()}}
_NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.BoolOp, ast.Compare, ast.IfExp,
          ast.Call, ast.Name, ast.Load, ast.Constant, ast.Add, ast.Sub, ast.Mult,
          ast.USub, ast.UAdd, ast.Not, ast.And, ast.Or, ast.Lt, ast.LtE, ast.Gt, ast.GtE,
          ast.Eq, ast.NotEq)
_ALLOWED_TEXT = ("numbers, the names of docs/agents.md, + - *, comparisons, and/or/not, "
                 "X if C else Y, min max abs clip sign")
#: Longest expression text, and most syntax nodes in one: what a module's rule needs
#: is a few dozen; the limits keep checking and evaluation cheap.
MAX_TEXT = 2000
MAX_NODES = 400


class Expression:
    """One validated, compiled expression of the vocabulary.

    Parameters
    ----------
    text : str or number
    where : str
        For messages: ``"module NAME: FIELD"``.
    names : sequence of str
        The names allowed here (default :data:`NAMES`).
    expected : callable, optional
        The module's own expected value, for the name ``expected``.
    """

    def __init__(self, text, where, *, names=NAMES, expected=None):
        if isinstance(text, bool) or not isinstance(text, (str, int, float)):
            raise MbaError(f"{where} = {_show(text)} is not allowed; allowed: an expression "
                           "(a string) or a number")
        if not isinstance(text, str):
            if not _finite_number(text):
                raise MbaError(f"{where} = {text} is not allowed; allowed: a finite number")
            text = repr(float(text)) if isinstance(text, float) else str(text)
        if len(text) > MAX_TEXT:
            raise MbaError(f"{where} = {_show(text)} is {len(text)} characters long; allowed: "
                           f"at most {MAX_TEXT}")
        try:
            tree = ast.parse(text.strip(), mode="eval")
            nodes = list(ast.walk(tree))
            if len(nodes) > MAX_NODES:
                raise MbaError(f"{where} = {_show(text)} has {len(nodes)} terms and operators; "
                               f"allowed: at most {MAX_NODES}")
            self._check(nodes, text, where, names, expected)
            self.text = ast.unparse(tree)
            self._code = compile(tree, f"<{where}>", "eval")
        except SyntaxError as exc:
            raise MbaError(f"{where} = {_show(text)} is not an expression ({exc.msg}); "
                           f"allowed: {_ALLOWED_TEXT}") from None
        except (ValueError, RecursionError, MemoryError):
            raise MbaError(f"{where} = {_show(text)} is not an expression (nested too deeply "
                           f"or too long); allowed: {_ALLOWED_TEXT}") from None
        self.where = where
        self._getters = tuple((n, expected if n == "expected" else _SENSED[n])
                              for n in self.used)

    def _check(self, nodes, text, where, names, expected):
        """Every node against the whitelist; sets ``used``, the names it reads."""
        callees = {id(n.func) for n in nodes if isinstance(n, ast.Call)}
        used = []
        for node in nodes:
            if not isinstance(node, _NODES):
                raise MbaError(f"{where} = {_show(text)}: {_node_text(node)} is not allowed; "
                               f"allowed: {_ALLOWED_TEXT}")
            if isinstance(node, ast.Constant) and not _finite_number(node.value):
                raise MbaError(f"{where} = {_show(text)}: the constant {node.value!r} is not "
                               "allowed; allowed: finite numbers")
            if isinstance(node, ast.Call):
                fn = node.func.id if isinstance(node.func, ast.Name) else None
                if fn not in FUNCTIONS or node.keywords:
                    raise MbaError(f"{where} = {_show(text)}: unknown function "
                                   f"{_show(fn or ast.unparse(node.func))}; allowed: "
                                   f"{', '.join(FUNCTIONS)}")
                lo, hi = FUNCTIONS[fn][1]
                if len(node.args) < lo or (hi is not None and len(node.args) > hi):
                    raise MbaError(f"{where} = {_show(text)}: {fn} takes "
                                   f"{lo if lo == hi else f'{lo} or more'} arguments, not "
                                   f"{len(node.args)}")
            elif isinstance(node, ast.Name) and id(node) not in callees:
                if node.id not in names:
                    extra = ("; this module declares no expected value" if
                             node.id == "expected" else "")
                    raise MbaError(f"{where}: unknown input {node.id!r}{extra}; allowed: "
                                   f"{', '.join(names)}")
                if node.id == "expected" and expected is None:
                    raise MbaError(f"{where}: 'expected' is used, but this module declares "
                                   "no expected value")
                if node.id not in used:
                    used.append(node.id)
        self.used = tuple(used)

    def __call__(self, s, senses):
        env = {n: get(s, senses) for n, get in self._getters}
        try:
            return float(eval(self._code, _GLOBALS, env))   # noqa: S307 - whitelisted
        except OverflowError:       # a product of large integer constants
            raise MbaError(f"{self.where} = {_show(self.text)} gives a number too large "
                           "for a float; allowed: expressions that stay finite") from None

    def __repr__(self):
        return f"Expression({self.text!r})"


def _finite_number(v):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(v) and abs(v) < 1e300
    except OverflowError:
        return False


def _node_text(node):
    kinds = {ast.Div: "'/'", ast.FloorDiv: "'//'", ast.Mod: "'%'", ast.Pow: "'**'",
             ast.Attribute: "an attribute", ast.Subscript: "a subscript",
             ast.Lambda: "a lambda", ast.List: "a list", ast.Tuple: "a tuple"}
    return kinds.get(type(node), f"{type(node).__name__}")


def _show(value, limit=60):
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


class RuleTable:
    """Table I as data: the expected value for the longest or shortest front URF.

    Parameters
    ----------
    table : dict
        ``select`` ("longest" or "shortest"), ``angles`` (five entries for A..E, each
        a number or an expression), ``clear`` (optional: the value when there is no
        obstacle in front).
    where : str
    """

    KEYS = ("select", "angles", "clear")

    def __init__(self, table, where):
        for key in table:
            if key not in self.KEYS:
                raise MbaError(f"{where}: unknown key {_show(key)}; allowed: "
                               f"{', '.join(self.KEYS)}")
        select = table.get("select")
        if select not in ("longest", "shortest"):
            raise MbaError(f"{where}.select = {_show(select)} is not allowed; allowed: "
                           "'longest' or 'shortest' (the front URF that picks the row)")
        angles = table.get("angles")
        if not isinstance(angles, list) or len(angles) != 5:
            raise MbaError(f"{where}.angles = {_show(angles)} is not allowed; allowed: five "
                           "entries, for A..E, each a number or an expression")
        self.select, self.where, self.text = select, where, "a rule table"
        self.angles = tuple(Expression(a, f"{where}.angles[{k}]") for k, a in enumerate(angles))
        self.clear = None if table.get("clear") is None else \
            Expression(table["clear"], f"{where}.clear")
        self._pick = _longest if select == "longest" else _shortest

    def __call__(self, s, senses):
        if self.clear is not None and _clear_front(s, senses):
            return self.clear(s, senses)
        return self.angles[self._pick(s.readings)](s, senses)

    def to_dict(self):
        out = {"select": self.select, "angles": [a.text for a in self.angles]}
        if self.clear is not None:
            out["clear"] = self.clear.text
        return out


# ----------------------------------------------------------------------- reward rules
def _finite(value, expr):
    if not math.isfinite(value):
        raise MbaError(f"{expr.where} = {_show(expr.text)} is {value}; allowed: expressions "
                       "that stay finite")
    return value


def change_reward(quantity, tolerance):
    """Eqs. (12) and (15): the change of |quantity| from before the action to after it."""
    def reward(before, after, senses):
        now = abs(_finite(quantity(after.sensation, senses), quantity))
        prev = abs(_finite(quantity(before.sensation, senses), quantity))
        return step_reward(now, prev, _finite(tolerance(None, senses), tolerance),
                           senses.u_zero)
    return reward


def expected_output_reward(expected, tolerance):
    """Eqs. (17)-(20): eps = |E[Y] - y| of the choice against the choice before."""
    def reward(before, after, senses):
        now = abs(_finite(expected(after.sensation, senses), expected) - after.y)
        prev = None if before is None else \
            abs(_finite(expected(before.sensation, senses), expected) - before.y)
        return step_reward(now, prev, _finite(tolerance(None, senses), tolerance),
                           senses.u_zero)
    return reward


def steer_oracle(expected):
    """The output a steering module's reward asks for: towards ``expected`` (degrees),
    0 (no preference) within :data:`STEER_DEADBAND` of the wheel."""
    def oracle(s, senses):
        d = expected(s, senses) - s.phi
        return sign(d) if abs(d) >= STEER_DEADBAND else 0.0
    return oracle


#: The named reward rules: name -> (judges, default tolerance, needs ``expected``).
REWARD_RULES = {"change": ("outcome", "theta_tolerance", False),
                "expected_output": ("choice", "eps_tolerance", True)}
