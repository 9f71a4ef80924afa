"""A self-contained HTML report: tables, inline SVG figures and an offline 3D viewer.

The page has no external resources (no CDN, no fonts to fetch), so it works opened from disk.
The 3D viewer is a small software renderer on a 2D canvas with a depth buffer, so surfaces,
gripper pads and contact points hide each other correctly (a contact on the far side of the
object is not drawn over its near face). It shows the axes, a scale bar, colour legends, and
lets the reader pick a grasp (in a list or by clicking its gripper) and a colour field.

The page records its own script errors (``window.onerror`` and ``console.error``) in the
``data-errors`` attribute of ``<html>`` and each viewer the number of pixels it painted in its
canvas' ``data-painted`` attribute (and ``data-points``: marked points drawn / not hidden by a
surface in front, of all), so a headless browser's ``--dump-dom`` can check them.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from softgrasp._files import write_text_atomic
from softgrasp.experiments.columns import column, format_value, is_missing, strict
from softgrasp.experiments.report import SceneContent, SurfaceState
from softgrasp.experiments.runner import TaskStatus

__all__ = ["Section", "render_report", "scene_json", "write_report", "SceneContent",
           "SurfaceState"]


@dataclass(frozen=True)
class Section:
    """One report section.

    Attributes:
        heading: Heading.
        paragraphs: Paragraphs (HTML-safe plain text).
        items: A numbered list (plain text).
        tables: (caption, rows) pairs; columns are shown by their label and unit.
        figures: (caption, path to an SVG) pairs.
        scene: An optional 3D view.
        folded: Shown closed.
    """

    heading: str
    paragraphs: Sequence[str] = ()
    tables: Sequence[tuple[str, Sequence[Mapping[str, Any]]]] = ()
    figures: Sequence[tuple[str, str | os.PathLike]] = ()
    scene: SceneContent | None = None
    items: Sequence[str] = ()
    folded: bool = False


_STYLE = """
body{font-family:sans-serif;max-width:1100px;margin:1.5em auto;padding:0 1em;color:#222;
line-height:1.4}
h1{font-size:1.6em}h2{font-size:1.3em;margin:1.2em 0 .4em}h3{font-size:1em;margin:.8em 0 .3em}
.scroll{overflow-x:auto;max-width:100%;margin:.3em 0 1.2em}
table{border-collapse:collapse;font-size:13px}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right;white-space:nowrap}
th{background:#f3f3f3;vertical-align:bottom;white-space:normal;min-width:3em;max-width:9em}td.text{text-align:left}
td.msg{text-align:left;max-width:32em;overflow:hidden;text-overflow:ellipsis}
tr.failed td{color:#777;background:#fafafa}
figure{margin:1em 0}figcaption{font-size:13px;color:#555}
figure svg{max-width:100%;height:auto}
.view canvas{border:1px solid #ccc;cursor:grab;max-width:100%;touch-action:none}
.controls{font-size:13px;margin:.3em 0}.controls select{max-width:28em}
.legend{font-size:12px;color:#333;margin:.2em 0}
.bar{display:inline-block;width:160px;height:10px;vertical-align:middle;margin:0 .4em;
border:1px solid #999}
.grasp-text{font-size:14px;margin:.3em 0;min-height:1.4em}
details>summary{cursor:pointer}details>summary h2{display:inline}
ol.sentences li{margin:.2em 0}
code{background:#f5f5f5;padding:1px 4px}
#softgrasp-errors{color:#b00;white-space:pre-wrap}
"""

# Recorded before anything else runs: a headless browser reads data-errors from the DOM.
_ERROR_HOOK = """
(function(){const root=document.documentElement, seen=[];root.setAttribute('data-errors','0');
function note(text){seen.push(String(text));root.setAttribute('data-errors',String(seen.length));
  const box=document.getElementById('softgrasp-errors');if(box)box.textContent=seen.join('\\n');}
window.addEventListener('error',e=>note(e.message||e));
window.addEventListener('unhandledrejection',e=>note(e.reason));
const original=console.error;console.error=function(){note(Array.from(arguments).join(' '));
  return original.apply(console,arguments);};})();
"""

_VIEWER_JS = """
function softgraspViewer(root, S){
  const canvas=root.querySelector('canvas'), ctx=canvas.getContext('2d');
  const W=canvas.width, H=canvas.height, img=ctx.createImageData(W,H), px=img.data;
  const zb=new Float32Array(W*H), F=S.faces, G=S.glyphs||[], fields=S.fields||{};
  const FIELD=[[48,18,59],[40,150,240],[60,220,120],[250,200,40],[180,20,10]];
  const QUAL=[[250,205,90],[235,120,60],[190,40,70],[110,20,120],[40,10,90]];
  function ramp(stops,t){t=Math.min(1,Math.max(0,isFinite(t)?t:0));const s=t*(stops.length-1),
    i=Math.min(stops.length-2,Math.floor(s)),f=s-i;
    return stops[i].map((v,k)=>v+(stops[i+1][k]-v)*f);}
  function css(stops){return 'linear-gradient(to right,'+stops.map(c=>'rgb('+c+')').join(',')+')';}
  // field ranges over every state, so that grasps compare on one scale
  const range={};Object.keys(fields).forEach(k=>{let hi=0;S.states.forEach(s=>{const v=
    (s.fields||{})[k];if(v)v.forEach(x=>{if(isFinite(x)&&x>hi)hi=x})});range[k]=hi>0?hi:1;});
  const gv=G.map(g=>g.value).filter(v=>v!==null&&isFinite(v));
  const glo=gv.length?Math.min(...gv):0, ghi=gv.length?Math.max(...gv):1;
  // fit the view to every state, its points and the pads
  let lo=[1e30,1e30,1e30],hi=[-1e30,-1e30,-1e30];
  function grow(p){for(let k=0;k<3;k++){lo[k]=Math.min(lo[k],p[k]);hi[k]=Math.max(hi[k],p[k]);}}
  S.states.forEach(s=>{s.positions.forEach(grow);s.points.forEach(grow)});
  G.forEach(g=>g.pads.forEach(b=>b.forEach(grow)));
  const c=[0,1,2].map(k=>(lo[k]+hi[k])/2);let r=1e-12;
  function reach(p){r=Math.max(r,Math.hypot(p[0]-c[0],p[1]-c[1],p[2]-c[2]))}
  S.states.forEach(s=>{s.positions.forEach(reach);s.points.forEach(reach)});
  G.forEach(g=>g.pads.forEach(b=>b.forEach(reach)));
  let yaw=-0.75,pitch=0.45,zoom=1,drag=null,travel=0,sel=S.selected,field=null;
  const gsel=root.querySelector('.sg-grasp'), fsel=root.querySelector('.sg-field');
  function state(){return S.states[sel>=0&&G[sel]?G[sel].state:0];}
  function proj(p){const cy=Math.cos(yaw),sy=Math.sin(yaw),cp=Math.cos(pitch),sp=Math.sin(pitch);
    const x=p[0]-c[0],y=p[1]-c[1],z=p[2]-c[2],X=cy*x+sy*y,Y=-sy*x+cy*y;
    const up=sp*Y+cp*z,depth=cp*Y-sp*z,s=zoom*0.42*Math.min(W,H)/r;
    return [W/2+s*X,H/2-s*up,depth];}
  function scale(){return zoom*0.42*Math.min(W,H)/r;}
  function put(i,rgb){px[4*i]=rgb[0];px[4*i+1]=rgb[1];px[4*i+2]=rgb[2];px[4*i+3]=255;}
  function tri(a,b,d,ca,cb,cd){const area=(b[0]-a[0])*(d[1]-a[1])-(b[1]-a[1])*(d[0]-a[0]);
    if(Math.abs(area)<1e-9)return;
    const x0=Math.max(0,Math.floor(Math.min(a[0],b[0],d[0]))),x1=Math.min(W-1,Math.ceil(
      Math.max(a[0],b[0],d[0]))),y0=Math.max(0,Math.floor(Math.min(a[1],b[1],d[1]))),
      y1=Math.min(H-1,Math.ceil(Math.max(a[1],b[1],d[1])));
    for(let y=y0;y<=y1;y++){const py=y+0.5;for(let x=x0;x<=x1;x++){const qx=x+0.5;
      const w0=((b[0]-qx)*(d[1]-py)-(b[1]-py)*(d[0]-qx))/area,
        w1=((d[0]-qx)*(a[1]-py)-(d[1]-py)*(a[0]-qx))/area,w2=1-w0-w1;
      if(w0<0||w1<0||w2<0)continue;const z=w0*a[2]+w1*b[2]+w2*d[2],i=y*W+x;
      if(z>=zb[i])continue;zb[i]=z;
      put(i,[0,1,2].map(k=>w0*ca[k]+w1*cb[k]+w2*cd[k]));}}}
  function line(p,q,rgb,width,bias,alpha){const n=Math.ceil(Math.hypot(q[0]-p[0],q[1]-p[1]))+1;
    for(let k=0;k<=n;k++){const t=k/n,x=p[0]+(q[0]-p[0])*t,y=p[1]+(q[1]-p[1])*t,
      z=p[2]+(q[2]-p[2])*t;for(let dx=0;dx<width;dx++)for(let dy=0;dy<width;dy++){
      const X=Math.round(x-width/2+dx),Y=Math.round(y-width/2+dy);
      if(X<0||Y<0||X>=W||Y>=H)continue;const i=Y*W+X;if(z-bias>=zb[i])continue;
      put(i,alpha<1?[0,1,2].map(k=>alpha*rgb[k]+(1-alpha)*px[4*i+k]):rgb);}}}
  function draw(){const st=state(),P=st.positions.map(proj),vals=(st.fields||{})[field];
    zb.fill(Infinity);for(let i=0;i<px.length;i+=4){px[i]=px[i+1]=px[i+2]=px[i+3]=255;}
    const cy=Math.cos(yaw),sy=Math.sin(yaw),cp=Math.cos(pitch),sp=Math.sin(pitch);
    const base=vals?null:[200,200,206];
    for(const f of F){const A=st.positions[f[0]],B=st.positions[f[1]],D=st.positions[f[2]];
      const u=[B[0]-A[0],B[1]-A[1],B[2]-A[2]],v=[D[0]-A[0],D[1]-A[1],D[2]-A[2]];
      const n=[u[1]*v[2]-u[2]*v[1],u[2]*v[0]-u[0]*v[2],u[0]*v[1]-u[1]*v[0]];
      const len=Math.hypot(n[0],n[1],n[2])||1,Y=(-sy*n[0]+cy*n[1])/len,Z=n[2]/len;
      const k=0.4+0.6*Math.abs(cp*Y-sp*Z);
      const cols=f.map(j=>(base||ramp(FIELD,vals[j]/range[field])).map(x=>x*k));
      tri(P[f[0]],P[f[1]],P[f[2]],cols[0],cols[1],cols[2]);}
    const bias=0.004*r;(S.lines||[]).forEach(s=>line(proj(s[0]),proj(s[1]),[150,150,150],1,
      bias,0.6));
    G.forEach((g,gi)=>{const rgb=ramp(QUAL,ghi>glo?(g.value-glo)/(ghi-glo):1),
      w=gi===sel?3:1,a=gi===sel?1:0.45;g.pads.forEach(b=>{const Q=b.map(proj);
        for(let i=0;i<8;i++)for(let k=0;k<3;k++){const j=i|(1<<k);
          if(j!==i)line(Q[i],Q[j],rgb,w,bias,a);}});
      g.segments.forEach(s=>line(proj(s[0]),proj(s[1]),rgb,w,bias,a));});
    ctx.putImageData(img,0,0);
    // read the canvas back: the pixels the surface and the grippers left (before the overlay)
    const back=ctx.getImageData(0,0,W,H).data;let painted=0;
    for(let i=0;i<back.length;i+=4)if(back[i]<250||back[i+1]<250||back[i+2]<250)painted++;
    let shown=0;st.points.forEach((p,i)=>{const q=proj(p),X=Math.round(q[0]),Y=Math.round(q[1]);
      if(X<0||Y<0||X>=W||Y>=H||q[2]-0.03*r>=zb[Y*W+X])return;shown++;
      ctx.fillStyle=st.groups[i]?'#e0218a':'#ffffff';ctx.strokeStyle='#000';ctx.lineWidth=1;
      ctx.beginPath();ctx.arc(q[0],q[1],3,0,2*Math.PI);ctx.fill();ctx.stroke();});
    ctx.font='12px sans-serif';
    G.forEach((g,gi)=>{const q=proj(g.center);ctx.fillStyle=gi===sel?'#000':'#555';
      ctx.fillText(g.label.split(' ')[0],q[0]+6,q[1]-6);});
    axes();bar();canvas.setAttribute('data-painted',String(painted));
    canvas.setAttribute('data-points',shown+'/'+st.points.length);}
  function axes(){const o=[W-50,H-50],cy=Math.cos(yaw),sy=Math.sin(yaw),cp=Math.cos(pitch),
    sp=Math.sin(pitch),L=32,cols=['#d62728','#2ca02c','#1f77b4'];
    [[1,0,0],[0,1,0],[0,0,1]].forEach((e,k)=>{const X=cy*e[0]+sy*e[1],Y=-sy*e[0]+cy*e[1],
      up=sp*Y+cp*e[2];ctx.strokeStyle=cols[k];ctx.lineWidth=2;ctx.beginPath();
      ctx.moveTo(o[0],o[1]);ctx.lineTo(o[0]+L*X,o[1]-L*up);ctx.stroke();ctx.fillStyle=cols[k];
      ctx.fillText(S.axis_labels[k],o[0]+(L+6)*X-3,o[1]-(L+6)*up+4);});}
  function bar(){const unit=S.length,perPixel=1/scale();let want=W*0.2*perPixel*unit.scale;
    const p10=Math.pow(10,Math.floor(Math.log10(want)));
    const nice=[1,2,5,10].map(m=>m*p10).filter(v=>v<=want).pop()||p10;
    const len=nice/unit.scale/perPixel,x=14,y=H-18;ctx.strokeStyle='#000';ctx.lineWidth=2;
    ctx.beginPath();ctx.moveTo(x,y);ctx.lineTo(x+len,y);ctx.moveTo(x,y-5);ctx.lineTo(x,y+5);
    ctx.moveTo(x+len,y-5);ctx.lineTo(x+len,y+5);ctx.stroke();ctx.fillStyle='#000';
    ctx.fillText(+nice.toPrecision(3)+' '+unit.unit,x+len/2-14,y-8);}
  function legend(){const box=root.querySelector('.sg-legend'),st=state(),parts=[];
    if(field&&(st.fields||{})[field]){const f=fields[field];parts.push('<div>object colour: '+
      f.label+' ['+f.unit+']: 0<span class="bar" style="background:'+css(FIELD)+'"></span>'+
      +(range[field]*f.scale).toPrecision(3)+'</div>');}
    else parts.push('<div>object: at rest (pick a grasp to see it deformed)</div>');
    if(G.length){const q=S.glyph_legend;parts.push('<div>gripper colour: '+q.label+' ['+q.unit+
      ']: '+(+(glo*q.scale).toPrecision(3))+'<span class="bar" style="background:'+css(QUAL)+
      '"></span>'+(+(ghi*q.scale).toPrecision(3))+' (thick: the grasp shown)</div>');}
    if(st.points.length)parts.push('<div>'+S.points_label+'</div>');
    box.innerHTML=parts.join('');
    const text=root.querySelector('.grasp-text');if(text)text.textContent=sel>=0&&G[sel]?
      G[sel].text:'';}
  function fillFields(){if(!fsel)return;const st=state(),have=Object.keys(st.fields||{});
    fsel.innerHTML='';have.forEach(k=>{const o=document.createElement('option');o.value=k;
      o.textContent=fields[k].label+' ['+fields[k].unit+']';fsel.appendChild(o);});
    if(!have.length){const o=document.createElement('option');o.textContent='(at rest)';
      fsel.appendChild(o);}
    if(have.indexOf(field)<0)field=have.length?have[0]:null;if(field)fsel.value=field;
    fsel.disabled=!have.length;}
  function select(i){sel=i;if(gsel)gsel.value=String(i);fillFields();legend();draw();}
  if(gsel){G.forEach((g,i)=>{const o=document.createElement('option');o.value=String(i);
    o.textContent=g.label+(g.value!==null&&isFinite(g.value)?' ('+
      (+(g.value*S.glyph_legend.scale).toPrecision(3))+' '+S.glyph_legend.unit+')':'');
    gsel.appendChild(o);});gsel.onchange=()=>select(+gsel.value);if(!G.length)
    gsel.parentNode.style.display='none';}
  if(fsel)fsel.onchange=()=>{field=fsel.value;legend();draw();};
  const reset=root.querySelector('.sg-reset');if(reset)reset.onclick=()=>{yaw=-0.75;
    pitch=0.45;zoom=1;draw();};
  canvas.addEventListener('pointerdown',e=>{drag=[e.clientX,e.clientY];travel=0;
    canvas.setPointerCapture(e.pointerId);});
  canvas.addEventListener('pointermove',e=>{if(!drag)return;const dx=e.clientX-drag[0],
    dy=e.clientY-drag[1];travel+=Math.abs(dx)+Math.abs(dy);yaw+=dx*0.01;
    pitch=Math.max(-1.5,Math.min(1.5,pitch+dy*0.01));drag=[e.clientX,e.clientY];draw();});
  canvas.addEventListener('pointerup',e=>{const was=drag;drag=null;if(!was||travel>3||
    !G.length)return;const b=canvas.getBoundingClientRect(),x=(e.clientX-b.left)*W/b.width,
    y=(e.clientY-b.top)*H/b.height;let best=-1,dist=25;G.forEach((g,i)=>{const q=proj(g.center),
    d=Math.hypot(q[0]-x,q[1]-y);if(d<dist){dist=d;best=i;}});if(best>=0)select(best);});
  canvas.addEventListener('wheel',e=>{e.preventDefault();zoom*=Math.exp(-e.deltaY*0.001);
    draw();},{passive:false});
  select(sel>=0&&sel<G.length?sel:(G.length?0:-1));}
"""


def _rounded(values: Any, digits: int = 6) -> Any:
    array = np.asarray(values, dtype=float)
    return strict(np.round(array, digits).tolist())


def scene_json(scene: SceneContent) -> str:
    """The viewer's data as strict JSON (NaN -> null), safe inside a ``<script>`` element."""
    def state(s: SurfaceState) -> dict[str, Any]:
        return {"positions": _rounded(np.asarray(s.positions).reshape(-1, 3)),
                "fields": {k: _rounded(v, 9) for k, v in s.fields.items()},
                "points": _rounded(np.asarray(s.points).reshape(-1, 3)),
                "groups": np.asarray(s.point_groups, dtype=int).reshape(-1).tolist()}

    def legend(c) -> dict[str, Any] | None:
        return None if c is None else {"label": c.label, "unit": c.unit, "scale": c.scale}

    data = {
        "faces": np.asarray(scene.faces, dtype=int).reshape(-1, 3).tolist(),
        "states": [state(s) for s in scene.states],
        "fields": {k: legend(c) for k, c in scene.fields.items()},
        "glyphs": [{"label": g.label, "value": strict(float(g.value)), "text": g.text,
                    "pads": _rounded(g.pads), "segments": _rounded(g.segments),
                    "center": _rounded(g.center), "state": int(g.state)}
                   for g in scene.glyphs],
        "glyph_legend": legend(scene.glyph_legend) or {"label": "", "unit": "", "scale": 1},
        "lines": _rounded(np.asarray(scene.lines, dtype=float).reshape(-1, 2, 3)),
        "selected": int(scene.selected), "length": legend(scene.length),
        "axis_labels": list(scene.axis_labels), "points_label": scene.points_label,
    }
    return json.dumps(data, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")


def _cell(name: str, value: Any) -> str:
    text = format_value(name, value)
    if name == "message":
        return f"<td class='msg' title='{html.escape(str(value or ''), quote=True)}'>" \
               f"{html.escape(text)}</td>"
    if isinstance(value, str) or name in ("task_id", "object", "metric", "parameter",
                                          "value", "meaning", "label", "column"):
        return f"<td class='text'>{html.escape(text)}</td>"
    return f"<td>{html.escape(text)}</td>"


def _table(rows: Sequence[Mapping[str, Any]]) -> str:
    if not rows:
        return "<p><em>(no rows)</em></p>"
    columns = [c for c in dict.fromkeys(k for row in rows for k in row)
               if not any(isinstance(r.get(c), list | dict) for r in rows)
               and not all(is_missing(r.get(c)) for r in rows)]  # no column of '-' only
    plain = set(columns) <= {"parameter", "value", "column", "label", "unit", "meaning"}
    head = "".join(f"<th title='{html.escape(c, quote=True)}'>"
                   f"{html.escape(c if plain else column(c).heading)}</th>" for c in columns)
    body = []
    for row in rows:
        failed = row.get("status", TaskStatus.OK) not in (TaskStatus.OK, None)
        cells = "".join(_cell(c, row.get(c)) for c in columns)
        body.append(f"<tr class='failed'>{cells}</tr>" if failed else f"<tr>{cells}</tr>")
    return f"<div class='scroll'><table><tr>{head}</tr>{''.join(body)}</table></div>"


def _inline_svg(path: str | os.PathLike) -> str:
    text = Path(path).read_text()
    start = text.find("<svg")
    return text[start:] if start >= 0 else f"<p>missing figure {html.escape(str(path))}</p>"


def _viewer(number: int, scene: SceneContent) -> str:
    name = f"view{number}"
    controls = ("<div class='controls'><label>grasp <select class='sg-grasp'></select></label> "
                "<label>colour <select class='sg-field'></select></label> "
                "<button type='button' class='sg-reset'>reset view</button></div>")
    return (f"<figure class='view' id='{name}'><canvas width='760' height='480'></canvas>"
            f"{controls}<div class='sg-legend legend'></div><p class='grasp-text'></p>"
            f"<figcaption>{html.escape(scene.caption)}</figcaption></figure>"
            f"<script type='application/json' id='{name}-data'>{scene_json(scene)}</script>"
            f"<script>softgraspViewer(document.getElementById('{name}'), JSON.parse("
            f"document.getElementById('{name}-data').textContent));</script>")


def render_report(title: str, sections: Sequence[Section], *, footer: str = "") -> str:
    """The report page as one HTML string."""
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<meta name='viewport' content='width=device-width'>"
             f"<title>{html.escape(title)}</title><script>{_ERROR_HOOK}</script>"
             f"<style>{_STYLE}</style><script>{_VIEWER_JS}</script></head><body>",
             f"<h1>{html.escape(title)}</h1><div id='softgrasp-errors'></div>"]
    for number, section in enumerate(sections):
        body = [f"<p>{p}</p>" for p in section.paragraphs]
        if section.items:
            body.append("<ol class='sentences'>" + "".join(
                f"<li>{html.escape(item)}</li>" for item in section.items) + "</ol>")
        if section.scene is not None:
            body.append(_viewer(number, section.scene))
        for caption, rows in section.tables:
            body.append(f"<h3>{html.escape(caption)}</h3>{_table(rows)}")
        for caption, path in section.figures:
            body.append(f"<figure>{_inline_svg(path)}<figcaption>{html.escape(caption)}"
                        f"</figcaption></figure>")
        heading = f"<h2>{html.escape(section.heading)}</h2>"
        if section.folded:
            parts.append(f"<details><summary>{heading}</summary>{''.join(body)}</details>")
        else:
            parts.append(f"<section>{heading}{''.join(body)}</section>")
    parts.append(f"<hr><p style='font-size:12px;color:#666'>{html.escape(footer)}</p>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(path: str | os.PathLike, title: str, sections: Sequence[Section], *,
                 footer: str = "") -> Path:
    """Write the report atomically to ``path``."""
    return write_text_atomic(path, render_report(title, sections, footer=footer))
