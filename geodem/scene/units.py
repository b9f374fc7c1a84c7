"""Quantities with units in scene files, converted to SI once.

A scene value may be a plain number (taken as SI) or a string such as
``"200 MPa"``, ``"2.5 mm"`` or ``"0.1 m/s"``. Each field declares the kind of
quantity it expects, and a unit of another kind is an error.
"""
import re

_UNITS = {
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "µm": 1e-6, "km": 1e3},
    "pressure": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9, "N/m^2": 1.0,
                 "N/mm^2": 1e6},
    "density": {"kg/m^3": 1.0, "g/cm^3": 1e3, "kg/m3": 1.0},
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "min": 60.0},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3, "mm/min": 1e-3 / 60, "cm/s": 1e-2},
    "force": {"N": 1.0, "kN": 1e3, "MN": 1e6},
    "mass": {"kg": 1.0, "g": 1e-3},
    "rate": {"1/s": 1.0, "/s": 1.0},
    "dimensionless": {"": 1.0, "%": 1e-2},
    # angles in degrees (a plain number is degrees; "%" is no angle)
    "angle": {"": 1.0, "deg": 1.0, "rad": 57.29577951308232},
}

#: The kinds of quantity a scene value may be.
UNIT_KINDS = tuple(_UNITS)

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


def parse_quantity(value, kind, key="value"):
    """Convert ``value`` to SI.

    Parameters
    ----------
    value : float, int or str
        A number (SI) or a string "<number> <unit>".
    kind : str
        The kind of quantity expected (a key of the unit table).
    key : str
        Scene key, used in the error message.

    Returns
    -------
    float

    Raises
    ------
    SceneError
        If the string cannot be read or the unit is of another kind.
    """
    from ..errors import SceneError

    if isinstance(value, bool):
        raise SceneError(key, f"expected a {kind} quantity, got a boolean")
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise SceneError(key, f"expected a {kind} quantity, got {type(value).__name__}")
    m = _NUMBER.match(value)
    if not m:
        raise SceneError(key, f"cannot read {value!r} as a number with a unit")
    number, unit = float(m.group(1)), m.group(2)
    table = _UNITS[kind]
    if unit not in table:
        known = ", ".join(u for u in table if u) or "none (a plain number)"
        raise SceneError(key, f"unit {unit!r} is not a {kind} unit (known: {known})")
    return number * table[unit]
