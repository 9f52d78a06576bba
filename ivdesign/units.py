"""The units an architecture file declares (`units=`), as the commands show them beside values.

Units are texts ('mm', 'rad'), never converted: a value is in the unit the file declares for it, and a
parameter without one is shown bare. Results files record them (meta "units"); the report prefers those
of the architecture file when it has it (it may have gained units since the run).
"""
from __future__ import annotations


def of(meta: dict | None, arch=None) -> dict[str, str]:
    """{name: unit}: the architecture's own units when it is given, else those the meta records."""
    if arch is not None:
        return dict(arch.units)
    return dict((meta or {}).get("units") or {})


def label(name: str, units: dict) -> str:
    """'R (mm)', or 'R' without a declared unit: an axis label."""
    unit = units.get(name)
    return f"{name} ({unit})" if unit else name


def after(value: str, name: str, units: dict) -> str:
    """'540 mm', or '540' without a declared unit: a value written with its unit."""
    unit = units.get(name)
    return f"{value} {unit}" if unit else value


def product(names, units: dict) -> str | None:
    """The unit of a volume of boxes over the parameters `names`: the product of their units, equal units
    gathered in the order they first come ('mm^4 rad^2'); a compound unit is bracketed before a power
    ('(m/s)^2'). None when a parameter has no declared unit."""
    counts: dict[str, int] = {}
    for n in names:
        unit = units.get(n)
        if not unit:
            return None
        counts[unit] = counts.get(unit, 0) + 1
    words = []
    for unit, k in counts.items():
        if k == 1:
            words.append(unit)
        else:
            simple = unit.isidentifier() or unit.isalpha()
            words.append(f"{unit if simple else f'({unit})'}^{k}")
    return " ".join(words)


def _groups(names, units: dict) -> dict[str, list[str]]:
    """{unit: the parameters of `names` declared in it}, in the order they first come."""
    groups: dict[str, list[str]] = {}
    for n in names:
        if units.get(n):
            groups.setdefault(units[n], []).append(n)
    return groups


def declared(names, units: dict) -> dict[str, str]:
    """{name: unit} of the parameters `names` that have a declared unit, in their order."""
    return {n: units[n] for n in names if units.get(n)}


def columns_text(names, units: dict) -> str:
    """In which units the values of the parameters `names` are written (a CSV's columns): 'R, r in mm and
    alpha in rad'; 'angles in radians' when none is declared."""
    groups = _groups(names, units)
    if not groups:
        return "angles in radians"
    said = " and ".join(f"{', '.join(ns)} in {unit}" for unit, ns in groups.items())
    missing = [n for n in names if not units.get(n)]
    return said + (f"; {', '.join(missing)} without a declared unit (angles in radians)" if missing else "")


def axes_text(names, units: dict) -> str:
    """One sentence saying in which units the design parameters `names` are drawn."""
    groups = _groups(names, units)
    if not groups:
        return ("Axes: the design parameters in the architecture file's own units; angles in radians (the file "
                "declares no units, so none is shown or converted).")
    said = "; ".join(f"{', '.join(ns)} in {unit}" for unit, ns in groups.items())
    missing = [n for n in names if not units.get(n)]
    rest = (f"; {', '.join(missing)} {'has' if len(missing) == 1 else 'have'} no declared unit (angles in radians)"
            if missing else "")
    return f"Axes: the design parameters in the units the architecture file declares ({said}{rest})."
