"""One style table for every figure: colour, marker and label of each engine and engine variant.

An engine declares its own style (``style = {"color": ..., "marker": ..., "label": ...}`` on its
engine object, :mod:`fiberdem.engines.base`); an engine that declares none gets the next free colour
of a fixed palette, so a new engine needs no edit here. A variant ``<engine>-<suffix>`` keeps its
engine's colour: the native engine's variants take a marker per suffix, every suffixed variant is
drawn hollow, and a line style separates the suffixes where lines are drawn.
"""

from __future__ import annotations

import functools

from ..engines import ENGINES, get_engine

#: colours handed to engines that declare none, in discovery order
PALETTE = ("C4", "C5", "C6", "C8", "C9", "C7")
#: markers of the native engine's variants, by suffix ("": the plain variant)
SUFFIX_MARKER = {"": "o", "vv": "s", "cutoff": "^"}
SUFFIX_LINESTYLE = {"": "-", "vv": "--", "cutoff": ":"}


@functools.cache
def engine_style(engine: str) -> dict:
    """``{"color", "marker", "label"}`` of ``engine``: its declared style, else a palette colour."""
    declared = {}
    try:
        declared = dict(getattr(get_engine(engine), "style", None) or {})
    except Exception:  # noqa: BLE001 - an engine that cannot be loaded is still drawn
        declared = {}
    names = [e for e in ENGINES]
    k = names.index(engine) if engine in names else len(names)
    return {"color": declared.get("color", PALETTE[k % len(PALETTE)]), "marker": declared.get("marker", "x"),
            "label": declared.get("label", engine)}


def suffix(variant: str) -> str:
    return variant.split("-", 1)[1] if "-" in variant else ""


def style(variant: str, engine: str) -> dict:
    """Matplotlib keywords for one engine variant: colour by engine; marker by engine (by suffix for
    the native variants); hollow for suffixed variants."""
    e = engine_style(engine)
    sfx = suffix(variant)
    marker = SUFFIX_MARKER.get(sfx, "x") if engine == "native" else e["marker"]
    return {"color": e["color"], "marker": marker, "markerfacecolor": "none" if sfx else e["color"]}


def linestyle(variant: str) -> str:
    return SUFFIX_LINESTYLE.get(suffix(variant), "-.")


def label(variant: str, integrator: str = "") -> str:
    return f"{variant} ({integrator})" if integrator else variant


def order(engine: str) -> int:
    """Sort key of an engine in legends and panels: the native engine first, then discovery order."""
    names = list(ENGINES)
    return names.index(engine) if engine in names else len(names)
