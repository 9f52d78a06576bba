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


def axes_text(names, units: dict) -> str:
    """One sentence saying in which units the design parameters `names` are drawn."""
    declared = [n for n in names if units.get(n)]
    if not declared:
        return ("Axes: the design parameters in the architecture file's own units; angles in radians (the file "
                "declares no units, so none is shown or converted).")
    groups: dict[str, list[str]] = {}
    for n in declared:
        groups.setdefault(units[n], []).append(n)
    said = "; ".join(f"{', '.join(ns)} in {unit}" for unit, ns in groups.items())
    missing = [n for n in names if not units.get(n)]
    rest = (f"; {', '.join(missing)} {'has' if len(missing) == 1 else 'have'} no declared unit (angles in radians)"
            if missing else "")
    return f"Axes: the design parameters in the units the architecture file declares ({said}{rest})."
