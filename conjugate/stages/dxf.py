"""DXF export (ezdxf) of the FS tooth (frame S1) and the CS tooth space (frame S2), in mm.

Layers: ``FS_TOOTH`` (left flank, tip line, right flank; placed at the major axis, i.e. shifted
by a along Y so both parts sit in S2 as at φ2 = 0) and ``CS_TOOTH_SPACE``. Arcs are exported as
true DXF ARC entities (counter-clockwise, degrees), lines as LINE.
"""
from __future__ import annotations

import math
from pathlib import Path

import ezdxf

from casefile.output import atomic_path

from conjugate.geometry.curves import Arc, Line


def _add(msp, pieces, layer: str, dy: float = 0.0) -> None:
    for pc in pieces:
        if isinstance(pc, Line):
            msp.add_line((pc.p0[0], pc.p0[1] + dy), (pc.p1[0], pc.p1[1] + dy), dxfattribs={"layer": layer})
        elif isinstance(pc, Arc):
            a0, a1 = sorted((pc.theta0, pc.theta1))
            if a1 - a0 < 1e-12:
                continue
            msp.add_arc((pc.center[0], pc.center[1] + dy), pc.radius, math.degrees(a0), math.degrees(a1),
                        dxfattribs={"layer": layer})


def write_dxf(case, ts, path: str | Path) -> Path:
    """FS tooth (at the major axis) and CS tooth space ``ts`` into one DXF file."""
    from conjugate.backlash.cycle import fs_tooth_pieces
    from conjugate.geometry.dca import DCAFlank

    doc = ezdxf.new("R2010", setup=True)
    doc.units = ezdxf.units.MM
    doc.layers.add("FS_TOOTH", color=5)
    doc.layers.add("CS_TOOTH_SPACE", color=1)
    msp = doc.modelspace()
    _add(msp, fs_tooth_pieces(DCAFlank.from_case(case)), "FS_TOOTH", dy=case.neutral.major_radius)
    _add(msp, ts.pieces, "CS_TOOTH_SPACE")
    with atomic_path(path) as tmp:
        doc.saveas(tmp)
    return Path(path)
