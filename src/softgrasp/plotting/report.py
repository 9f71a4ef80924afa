"""A self-contained HTML report: tables, inline SVG figures and an offline 3D contact viewer.

The page has no external resources (no CDN, no fonts to fetch), so it works opened from disk.
"""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from softgrasp._files import write_text_atomic


@dataclass(frozen=True)
class Scene3D:
    """A deformed object with its contacts, for the interactive viewer (the paper's Fig. 1).

    Attributes:
        positions: Deformed surface vertex positions [m], shape (v, 3).
        faces: Surface triangles, shape (f, 3).
        displacement: Displacement magnitude per vertex [m], shape (v,) (the colour).
        contacts: Contact points [m], shape (k, 3).
        contact_fingers: Finger id per contact (0 left, 1 right), shape (k,).
        caption: Text shown under the viewer.
        color_label, color_unit, color_scale: Legend of the colour: ``displacement * scale``
            shown in ``unit`` (default millimetres).
        points_label: Legend of the marked points.
    """

    positions: ArrayLike
    faces: ArrayLike
    displacement: ArrayLike
    contacts: ArrayLike = field(default_factory=lambda: np.zeros((0, 3)))
    contact_fingers: ArrayLike = field(default_factory=lambda: np.zeros(0, dtype=int))
    caption: str = ""
    color_label: str = "displacement"
    color_unit: str = "mm"
    color_scale: float = 1e3
    points_label: str = "contacts: white = left, pink = right finger"

    def to_json(self) -> str:
        def rounded(a, digits=6):
            return np.round(np.asarray(a, dtype=float), digits).tolist()

        return json.dumps({
            "positions": rounded(self.positions),
            "faces": np.asarray(self.faces, dtype=int).tolist(),
            "displacement": rounded(self.displacement, 8),
            "contacts": rounded(np.asarray(self.contacts).reshape(-1, 3)),
            "fingers": np.asarray(self.contact_fingers, dtype=int).tolist(),
            "legend": {"label": self.color_label, "unit": self.color_unit,
                       "scale": float(self.color_scale), "points": self.points_label},
        })


@dataclass(frozen=True)
class Section:
    """One report section: a heading, paragraphs, tables, figures and an optional 3D scene."""

    heading: str
    paragraphs: Sequence[str] = ()
    tables: Sequence[tuple[str, Sequence[Mapping[str, Any]]]] = ()
    figures: Sequence[tuple[str, str | os.PathLike]] = ()  # (caption, path to an SVG)
    scene: Scene3D | None = None


_STYLE = """
body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:13px}
td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:#f3f3f3}
figure{margin:1em 0}figcaption{font-size:13px;color:#555}
figure svg{max-width:100%;height:auto}.viewer{border:1px solid #ccc;cursor:grab}
code{background:#f5f5f5;padding:1px 4px}
"""

# A small painter's-algorithm renderer on a 2D canvas: drag to rotate, wheel to zoom.
_VIEWER_JS = """
function softgraspViewer(canvas, scene){
  const ctx=canvas.getContext('2d'), P=scene.positions, F=scene.faces, D=scene.displacement;
  let c=[0,0,0]; P.forEach(p=>{for(let i=0;i<3;i++)c[i]+=p[i]/P.length});
  let r=0; P.forEach(p=>{r=Math.max(r,Math.hypot(p[0]-c[0],p[1]-c[1],p[2]-c[2]))});
  const dmax=Math.max(1e-12,...D); let yaw=0.6,pitch=-0.35,zoom=1, drag=null;
  function col(t){t=Math.min(1,Math.max(0,t));const a=[[48,18,59],[40,150,240],[60,220,120],
    [250,200,40],[180,20,10]];const s=t*4,i=Math.min(3,Math.floor(s)),f=s-i;
    return a[i].map((v,k)=>Math.round(v+(a[i+1][k]-v)*f));}
  function proj(p){const x=p[0]-c[0],y=p[1]-c[1],z=p[2]-c[2];
    const x1=Math.cos(yaw)*x+Math.sin(yaw)*y, y1=-Math.sin(yaw)*x+Math.cos(yaw)*y;
    const y2=Math.cos(pitch)*y1-Math.sin(pitch)*z, z2=Math.sin(pitch)*y1+Math.cos(pitch)*z;
    const s=zoom*0.45*Math.min(canvas.width,canvas.height)/r;
    return [canvas.width/2+s*x1, canvas.height/2-s*z2, y2];}
  function draw(){ctx.clearRect(0,0,canvas.width,canvas.height);
    const Q=P.map(proj), L=[0.3,-0.6,0.75];
    const tris=F.map(f=>{const a=Q[f[0]],b=Q[f[1]],d=Q[f[2]];
      return [f,(a[2]+b[2]+d[2])/3,(b[0]-a[0])*(d[1]-a[1])-(b[1]-a[1])*(d[0]-a[0])]});
    tris.sort((u,v)=>v[1]-u[1]);
    for(const [f,depth,area] of tris){const a=Q[f[0]],b=Q[f[1]],d=Q[f[2]];
      const t=(D[f[0]]+D[f[1]]+D[f[2]])/(3*dmax), k=area<0?1.0:0.55, rgb=col(t).map(v=>
      Math.round(v*k));ctx.fillStyle=`rgb(${rgb})`;ctx.strokeStyle='rgba(0,0,0,0.15)';
      ctx.beginPath();ctx.moveTo(a[0],a[1]);ctx.lineTo(b[0],b[1]);ctx.lineTo(d[0],d[1]);
      ctx.closePath();ctx.fill();ctx.stroke();}
    scene.contacts.forEach((p,i)=>{const q=proj(p);ctx.fillStyle=scene.fingers[i]?'#e0218a':
      '#ffffff';ctx.strokeStyle='#000';ctx.beginPath();ctx.arc(q[0],q[1],3,0,7);ctx.fill();
      ctx.stroke();});
    ctx.fillStyle='#000';ctx.font='12px sans-serif';
    const g=scene.legend;ctx.fillText(g.label+' 0 .. '+(dmax*g.scale).toFixed(2)+' '+g.unit+
      '; '+g.points+'; drag to rotate, wheel to zoom',8,canvas.height-8);}
  canvas.onmousedown=e=>{drag=[e.clientX,e.clientY]};window.addEventListener('mouseup',
    ()=>{drag=null});canvas.onmousemove=e=>{if(!drag)return;yaw+=(e.clientX-drag[0])*0.01;
    pitch+=(e.clientY-drag[1])*0.01;drag=[e.clientX,e.clientY];draw()};
  canvas.onwheel=e=>{e.preventDefault();zoom*=Math.exp(-e.deltaY*0.001);draw()};draw();}
"""


def _format(value: Any) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return f"{value:.4g}"
    return html.escape(str(value))


def _table(rows: Sequence[Mapping[str, Any]]) -> str:
    if not rows:
        return "<p><em>(no rows)</em></p>"
    columns = list(dict.fromkeys(k for row in rows for k in row))
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{_format(row.get(c, ''))}</td>" for c in columns)
                   + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _inline_svg(path: str | os.PathLike) -> str:
    text = Path(path).read_text()
    start = text.find("<svg")
    return text[start:] if start >= 0 else f"<p>missing figure {html.escape(str(path))}</p>"


def render_report(title: str, sections: Sequence[Section], *, footer: str = "") -> str:
    """The report page as one HTML string."""
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             f"</title><style>{_STYLE}</style><script>{_VIEWER_JS}</script></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    for number, section in enumerate(sections):
        parts.append(f"<h2>{html.escape(section.heading)}</h2>")
        parts.extend(f"<p>{p}</p>" for p in section.paragraphs)
        for caption, rows in section.tables:
            parts.append(f"<h3>{html.escape(caption)}</h3>{_table(rows)}")
        for caption, path in section.figures:
            parts.append(f"<figure>{_inline_svg(path)}<figcaption>{html.escape(caption)}"
                         f"</figcaption></figure>")
        if section.scene is not None:
            canvas = f"viewer{number}"
            parts.append(f"<figure><canvas id='{canvas}' class='viewer' width='720' "
                         f"height='480'></canvas><figcaption>"
                         f"{html.escape(section.scene.caption)}</figcaption></figure>"
                         f"<script>softgraspViewer(document.getElementById('{canvas}'), "
                         f"{section.scene.to_json()});</script>")
    parts.append(f"<hr><p style='font-size:12px;color:#666'>{html.escape(footer)}</p>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(path: str | os.PathLike, title: str, sections: Sequence[Section], *,
                 footer: str = "") -> Path:
    """Write the report atomically to ``path``."""
    return write_text_atomic(path, render_report(title, sections, footer=footer))
