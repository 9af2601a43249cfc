// soid_geo explorer: the region of a sphere-of-influence diagram at any mu, live.
//
// One ES module for both places it runs: the notebook widget (anywidget hands
// it a model synced with the kernel) and the page written by Explorer.save()
// (a small model of the same shape, filled from data inside the page).  It
// needs nothing but the browser: WebGL2 draws the faces, the boundary and the
// points, a 2D canvas the basemap tiles and the spectrum.
//
// The region at mu is a threshold query: a face is kept when its threshold is
// <= mu.  The kernel sends each face's *rank* among the sorted distinct
// thresholds (uint32) and those thresholds (float64).  The page turns mu into
// r = how many thresholds are <= mu (a binary search in float64, exact), and
// the GPU keeps a face when rank < r and draws an edge of the boundary when
// exactly one of its two faces is kept: integer comparisons, so the drawn
// region is the reconstruction's region at any mu, ties included.
// SPDX-License-Identifier: BSD-3-Clause

const FILL = [0.22, 0.49, 0.78, 0.42];
const STROKE = [0.06, 0.2, 0.42, 1.0];
const POINT = [0.16, 0.16, 0.16];
const NONE = 0xffffffff;
const COLOURS = {
  n_parts: "#1f77b4", n_holes: "#ff7f0e", n_free: "#2ca02c",
  n_nonman: "#d62728", n_uncov: "#9467bd",
};
const NAMES = {
  n_parts: "parts", n_holes: "holes", n_free: "free edges",
  n_nonman: "non-manifold points", n_uncov: "uncovered points",
};
const CSS = `
.soid-x{font:13px system-ui,sans-serif;color:#222;display:flex;flex-direction:column;gap:6px}
.soid-x .row{display:flex;flex-wrap:wrap;align-items:center;gap:6px}
.soid-x input[type=range]{flex:1 1 260px;min-width:160px}
.soid-x input[type=number]{width:8.5em}
.soid-x button,.soid-x select{font:inherit;padding:2px 8px}
.soid-x .panes{display:flex;flex-wrap:wrap;gap:8px}
.soid-x .map{position:relative;flex:1 1 400px;height:440px;border:1px solid #bbb;
  background:#f4f3ef;overflow:hidden;cursor:grab;touch-action:none}
.soid-x .map canvas{position:absolute;left:0;top:0;width:100%;height:100%}
.soid-x .spec{flex:0 0 340px;height:440px;border:1px solid #ddd;position:relative}
.soid-x .spec canvas{width:100%;height:100%}
.soid-x .note{position:absolute;right:4px;bottom:2px;font-size:11px;color:#555;
  background:rgba(255,255,255,.7);padding:0 3px}
.soid-x .counts b{margin-left:.6em}
`;

// -- data ------------------------------------------------------------------
function typed(value, Type) {
  // a binary trait arrives as a DataView (widget) or an ArrayBuffer (page)
  if (value == null) return new Type(0);
  if (value instanceof Type) return value;
  const buf = value.buffer ? value.buffer : value;
  const off = value.byteOffset || 0;
  const len = (value.byteLength !== undefined ? value.byteLength : buf.byteLength);
  if (off % Type.BYTES_PER_ELEMENT === 0) return new Type(buf, off, len / Type.BYTES_PER_ELEMENT);
  return new Type(buf.slice(off, off + len));
}

function upperBound(sorted, x) {
  // how many of sorted (ascending float64) are <= x
  let lo = 0, hi = sorted.length;
  while (lo < hi) {
    const mid = (lo + hi) >>> 1;
    if (sorted[mid] <= x) lo = mid + 1; else hi = mid;
  }
  return lo;
}

// -- WebGL ---------------------------------------------------------------------
// A slider move must not redraw 200k triangles: software WebGL (SwiftShader,
// what headless chromium and GPU-less machines run) takes 0.2 s for that at
// 100k points, and the points another 0.12 s.  So the map keeps two layers
// drawn once per view (pan, zoom, resize): every pixel's face *rank* (an
// R32UI texture: each pixel centre lies in exactly one triangle of the
// triangulation, the one the GPU fills it with, so this is the picture of
// the kept faces at any mu) and the points (RGBA).  A slider move is then
// one full-screen pass (a pixel is in the region when its rank < r) and the
// boundary lines, selected in JavaScript (the edges with exactly one kept
// face, a few ms) and drawn from a small element buffer.  Measured at 100k
// points in SwiftShader: 1.5 s a move when every edge went through the
// vertex shader and the faces were redrawn; instanced draws took 40 s.
const VS = `#version 300 es
precision highp float;
in vec2 a_xy; uniform vec4 u_view; uniform vec2 u_shift; uniform float u_size;
void main() {
  gl_Position = vec4((a_xy - u_view.xy) * u_view.zw + u_shift, 0.0, 1.0);
  gl_PointSize = u_size;
}`;
const FS_POINT = `#version 300 es
precision highp float; uniform vec4 u_colour; out vec4 colour;
void main() {
  vec2 d = gl_PointCoord - 0.5;
  if (dot(d, d) > 0.25) discard;
  colour = vec4(u_colour.rgb * u_colour.a, u_colour.a);
}`;
const FS = `#version 300 es
precision highp float; uniform vec4 u_colour; out vec4 colour;
void main() { colour = vec4(u_colour.rgb * u_colour.a, u_colour.a); }`;
// the rank layer: each face's corners carry its rank (faces de-indexed)
const VS_RANK = `#version 300 es
precision highp float; precision highp int;
in vec2 a_xy; in uint a_rank; uniform vec4 u_view; flat out uint v_rank;
void main() { gl_Position = vec4((a_xy - u_view.xy) * u_view.zw, 0.0, 1.0); v_rank = a_rank; }`;
const FS_RANK = `#version 300 es
precision highp float; precision highp int;
flat in uint v_rank; out uint rank;
void main() { rank = v_rank; }`;
// a slider move: one triangle over the canvas, the fill where rank < r over the points
const VS_FULL = `#version 300 es
void main() {
  vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
  gl_Position = vec4(p, 0.0, 1.0);
}`;
// The stroke is the region's edge in pixels (a pixel whose neighbour at
// u_step differs), so its cost does not grow with the boundary: at 1M points
// and mu 0.8 the boundary has 790k edges, 7.5 s of lines in software WebGL.
const FS_FULL = `#version 300 es
precision highp float; precision highp int; precision highp usampler2D;
uniform highp usampler2D u_rank; uniform sampler2D u_points; uniform uint u_r;
uniform int u_step; uniform vec4 u_colour; uniform vec4 u_stroke; uniform ivec2 u_offset;
out vec4 colour;
ivec2 top;
// u_offset: where the layers' pixel (0, 0) is on the canvas (not 0 while a drag
// shows the layers drawn before it; what they do not cover is blank till the drop)
bool covered(ivec2 p) { return all(greaterThanEqual(p, ivec2(0))) && all(lessThanEqual(p, top)); }
int state(ivec2 p) {  // 1 kept, 0 not, -1 no layer there (a pan's blank strip)
  ivec2 q = clamp(p, ivec2(0), top) - u_offset;
  if (!covered(q)) return -1;
  return texelFetch(u_rank, q, 0).r < u_r ? 1 : 0;
}
bool differs(int a, ivec2 p) { int b = state(p); return b >= 0 && b != a; }
void main() {
  top = textureSize(u_rank, 0) - 1;
  ivec2 px = ivec2(gl_FragCoord.xy);
  int s0 = state(px);
  bool in0 = s0 == 1;
  if (s0 >= 0 && (differs(s0, px + ivec2(u_step, 0)) || differs(s0, px - ivec2(u_step, 0)) ||
                  differs(s0, px + ivec2(0, u_step)) || differs(s0, px - ivec2(0, u_step)))) {
    colour = vec4(u_stroke.rgb * u_stroke.a, u_stroke.a);
    return;
  }
  vec4 under = covered(px - u_offset) ? texelFetch(u_points, px - u_offset, 0) : vec4(0.0);
  float k = in0 ? u_colour.a : 0.0;
  colour = vec4(u_colour.rgb * k, k) + under * (1.0 - k);
}`;
// Below this many boundary edges each is also drawn as a line, so that a
// hole or a sliver thinner than a pixel still shows.
const LINE_LIMIT = 20000;
// Layers that take longer than this to draw are shifted during a pan (see drawNow).
const SLOW_LAYERS_MS = 60;

function program(gl, vs, fs) {
  const p = gl.createProgram();
  for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    gl.attachShader(p, s);
  }
  gl.bindAttribLocation(p, 0, "a_xy");
  gl.bindAttribLocation(p, 1, "a_rank");
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
  const loc = (n) => gl.getUniformLocation(p, n);
  return { p, loc };
}

function indexed(gl, xyBuf, indices, usage) {
  // a VAO drawing the shared positions through its own element buffer
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  gl.bindBuffer(gl.ARRAY_BUFFER, xyBuf);
  gl.enableVertexAttribArray(0);
  gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
  const buf = gl.createBuffer();
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, buf);
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, indices, usage || gl.STATIC_DRAW);
  gl.bindVertexArray(null);
  return { vao, buf };
}

class MapView {
  constructor(box, spec) {
    this.box = box;
    this.spec = spec;
    this.tiles = document.createElement("canvas");
    this.canvas = document.createElement("canvas");
    box.append(this.tiles, this.canvas);
    const gl = this.canvas.getContext("webgl2", { premultipliedAlpha: true, antialias: false,
                                                  preserveDrawingBuffer: true });
    if (!gl) throw new Error("this browser has no WebGL2: the map cannot be drawn");
    this.gl = gl;
    this.prog = program(gl, VS, FS);
    this.pointProg = program(gl, VS, FS_POINT);
    this.rankProg = program(gl, VS_RANK, FS_RANK);
    this.fullProg = program(gl, VS_FULL, FS_FULL);
    this.layersAt = null;  // the view the two layers were drawn for
    this.layersView = null;  // ... as {cx, cy, scale, W, H}
    this.layerMs = 0;  // how long drawing them took (GPU waited for)
    this.dragging = false;  // a pan in progress: see drawNow
    this.slowLayersMs = SLOW_LAYERS_MS;
    this.offset = [0, 0];
    this.r = 0;
    this.view = { cx: 0, cy: 0, scale: 1 };  // world centre and pixels per world unit
    this.tileCache = new Map();
    this.basemapState = spec.basemap ? "trying" : "off";
    this.frame = 0;
  }

  setData(xy, tri, rank, edges, order) {
    // tri: 3 vertex indices a face, rank: the face's rank; edges: {v: 2 vertex
    // indices an edge, lo: the lower rank of its two faces (ascending), hi:
    // the higher one (NONE on the hull)}; order: the points, shuffled
    const gl = this.gl;
    this.xyBuf = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, this.xyBuf);
    gl.bufferData(gl.ARRAY_BUFFER, xy, gl.STATIC_DRAW);
    const m = rank.length, corners = new Float32Array(6 * m), cornerRank = new Uint32Array(3 * m);
    for (let c = 0; c < 3 * m; c++) {
      const i = tri[c];
      corners[2 * c] = xy[2 * i]; corners[2 * c + 1] = xy[2 * i + 1];
      cornerRank[c] = rank[(c / 3) | 0];
    }
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    for (const [at, data, size] of [[0, corners, 2], [1, cornerRank, 1]]) {
      gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer());
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
      gl.enableVertexAttribArray(at);
      if (at === 0) gl.vertexAttribPointer(at, size, gl.FLOAT, false, 0, 0);
      else gl.vertexAttribIPointer(at, size, gl.UNSIGNED_INT, 0, 0);
    }
    gl.bindVertexArray(null);
    this.faces = { vao, n: m };
    this.edges = edges;
    this.scratch = new Uint32Array(2 * LINE_LIMIT + 2);
    this.boundary = indexed(gl, this.xyBuf, new Uint32Array(0), gl.DYNAMIC_DRAW);
    this.boundaryAt = -1;
    this.nBoundary = 0;
    this.points = indexed(gl, this.xyBuf, order);
    this.nPoints = order.length;
    this.layersAt = null;
  }

  layerTargets(w, h) {
    // the rank (R32UI) and points (RGBA8) layers, at the canvas' size
    const gl = this.gl;
    if (this.targets && this.targets.w === w && this.targets.h === h) return this.targets;
    if (this.targets) {
      for (const t of [this.targets.rank, this.targets.points]) {
        gl.deleteTexture(t.tex); gl.deleteFramebuffer(t.fb);
      }
    }
    const make = (internal, format, type) => {
      const tex = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, tex);
      gl.texImage2D(gl.TEXTURE_2D, 0, internal, w, h, 0, format, type, null);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
      const fb = gl.createFramebuffer();
      gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
      gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
      return { tex, fb };
    };
    this.targets = { w, h, rank: make(gl.R32UI, gl.RED_INTEGER, gl.UNSIGNED_INT),
                     points: make(gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE) };
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return this.targets;
  }

  selectBoundary(r) {
    // edges with exactly one kept face: lo < r <= hi (integer ranks, exact)
    if (r === this.boundaryAt) return;
    // (more than LINE_LIMIT: none drawn as lines, the pixels' stroke alone)
    const { v, lo, hi } = this.edges, out = this.scratch;
    const end = upperBound(lo, r - 1), most = 2 * LINE_LIMIT;
    let k = 0;
    for (let e = 0; e < end && k <= most; e++) {
      if (hi[e] >= r) { out[k] = v[2 * e]; out[k + 1] = v[2 * e + 1]; k += 2; }
    }
    if (k > most) k = 0;
    const gl = this.gl;  // the element buffer binding belongs to the VAO: bind that first
    gl.bindVertexArray(this.boundary.vao);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, out.subarray(0, k), gl.DYNAMIC_DRAW);
    this.nBoundary = k / 2;
    this.boundaryAt = r;
  }

  resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, this.box.clientWidth), h = Math.max(1, this.box.clientHeight);
    for (const c of [this.canvas, this.tiles]) {
      if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
        c.width = Math.round(w * dpr);
        c.height = Math.round(h * dpr);
      }
    }
    this.w = w; this.h = h; this.dpr = dpr;
  }

  fit(b) {
    // b: [xmin, ymin, xmax, ymax] in world units
    this.resize();
    const dx = Math.max(b[2] - b[0], 1e-9), dy = Math.max(b[3] - b[1], 1e-9);
    this.view.cx = (b[0] + b[2]) / 2;
    this.view.cy = (b[1] + b[3]) / 2;
    this.view.scale = 0.92 * Math.min(this.w / dx, this.h / dy);
    this.draw();
  }

  toWorld(px, py) {
    const v = this.view;
    return [v.cx + (px - this.w / 2) / v.scale, v.cy - (py - this.h / 2) / v.scale];
  }

  visibleFraction() {
    const b = this.spec.bounds;
    const [x0, y1] = this.toWorld(0, 0), [x1, y0] = this.toWorld(this.w, this.h);
    const ix = Math.max(0, Math.min(x1, b[2]) - Math.max(x0, b[0]));
    const iy = Math.max(0, Math.min(y1, b[3]) - Math.max(y0, b[1]));
    const area = Math.max((b[2] - b[0]) * (b[3] - b[1]), 1e-18);
    return Math.min(1, (ix * iy) / area);
  }

  draw() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => { this.frame = 0; this.drawNow(); });
  }

  stage(name) {
    // with profiling on (api.profile(true)): the ms since the last stage, the GPU
    // waited for (a one-pixel read), so each stage's drawing is counted in it
    if (!this.stages) return;
    const gl = this.gl, fb = gl.getParameter(gl.READ_FRAMEBUFFER_BINDING);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, null);  // the canvas: RGBA8 whatever is drawn to
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fb);
    const now = performance.now();
    if (name) this.stages[name] = now - this.stageAt;
    this.stageAt = now;
  }

  drawLayers(view, t) {
    // once per view: every pixel's face rank, and the points (thinned)
    const gl = this.gl;
    gl.disable(gl.BLEND);
    gl.bindFramebuffer(gl.FRAMEBUFFER, t.rank.fb);
    gl.viewport(0, 0, t.w, t.h);
    gl.clearBufferuiv(gl.COLOR, 0, new Uint32Array([NONE, 0, 0, 0]));  // outside: never kept
    gl.useProgram(this.rankProg.p);
    gl.uniform4fv(this.rankProg.loc("u_view"), view);
    gl.bindVertexArray(this.faces.vao);
    gl.drawArrays(gl.TRIANGLES, 0, 3 * this.faces.n);
    this.stage("rank layer");
    gl.bindFramebuffer(gl.FRAMEBUFFER, t.points.fb);
    gl.clearColor(0, 0, 0, 0);
    gl.clear(gl.COLOR_BUFFER_BIT);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    // fewer and fainter points the more share a pixel
    const visible = this.nPoints * this.visibleFraction();
    const perPx = visible / Math.max(this.w * this.h, 1);
    const shown = Math.min(this.nPoints,
                           Math.max(20000, Math.round(this.nPoints * 0.6 / Math.max(perPx, 1e-9))));
    // dot size from the spacing of the shown points, opacity so that they
    // cover about a third of the pixels they fall on: dense layers fade
    const spacing = 1 / Math.sqrt(Math.max((perPx * shown) / this.nPoints, 1e-12));
    const size = Math.max(1.5, Math.min(5, 0.3 * spacing));
    const cover = ((perPx * shown) / this.nPoints) * size * size * 0.785;
    const alpha = Math.max(0.04, Math.min(0.6, 0.3 / Math.max(cover, 1e-9)));
    this.pointsDrawn = shown;
    gl.useProgram(this.pointProg.p);
    gl.uniform4fv(this.pointProg.loc("u_view"), view);
    gl.uniform2f(this.pointProg.loc("u_shift"), 0, 0);
    gl.uniform4fv(this.pointProg.loc("u_colour"), [...POINT, alpha]);
    gl.uniform1f(this.pointProg.loc("u_size"), size * this.dpr);
    gl.bindVertexArray(this.points.vao);
    gl.drawElements(gl.POINTS, shown, gl.UNSIGNED_INT, 0);
    this.stage("points layer");
    gl.bindVertexArray(null);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, t.w, t.h);
  }

  drawNow() {
    this.resize();
    const gl = this.gl, v = this.view, o = this.spec.origin;
    this.drawTiles();
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.clearColor(0, 0, 0, 0);
    gl.clear(gl.COLOR_BUFFER_BIT);
    if (!this.xyBuf) return;
    if (this.stages) { this.stages = {}; this.stage(null); }
    // world -> clip: positions are relative to the origin (float32 keeps metres)
    const view = [v.cx - o[0], v.cy - o[1], (2 * v.scale) / this.w, (2 * v.scale) / this.h];
    const W = this.canvas.width, H = this.canvas.height;
    const key = [...view, W, H].join(",");
    const t = this.layerTargets(W, H);
    // A pan moves the picture, not the data: while the pointer is down, layers
    // that were slow to draw (a million faces in software WebGL: seconds) are
    // shown shifted by the drag, and drawn again for the new view on the drop.
    let offset = [0, 0];
    const lv = this.layersView;
    if (this.layersAt !== key && this.dragging && lv && lv.scale === v.scale &&
        lv.W === W && lv.H === H && this.layerMs > this.slowLayersMs) {
      offset = [Math.round((lv.cx - v.cx) * v.scale * this.dpr),
                Math.round((lv.cy - v.cy) * v.scale * this.dpr)];
    } else if (this.layersAt !== key) {
      const t0 = performance.now();
      this.drawLayers(view, t);
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, null);  // wait for the GPU: the real cost
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
      this.layerMs = performance.now() - t0;
      this.layersAt = key;
      this.layersView = { cx: v.cx, cy: v.cy, scale: v.scale, W, H };
    }
    this.offset = offset;
    // the region over the points, then its boundary
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.disable(gl.BLEND);
    gl.useProgram(this.fullProg.p);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, t.rank.tex);
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D, t.points.tex);
    gl.uniform1i(this.fullProg.loc("u_rank"), 0);
    gl.uniform1i(this.fullProg.loc("u_points"), 1);
    gl.uniform1ui(this.fullProg.loc("u_r"), this.r);
    gl.uniform4fv(this.fullProg.loc("u_colour"), FILL);
    gl.uniform4fv(this.fullProg.loc("u_stroke"), STROKE);
    gl.uniform1i(this.fullProg.loc("u_step"), Math.max(1, Math.round(this.dpr)));
    gl.uniform2i(this.fullProg.loc("u_offset"), offset[0], offset[1]);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    this.stage("fill");
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    gl.useProgram(this.prog.p);
    gl.uniform4fv(this.prog.loc("u_view"), view);
    gl.uniform4fv(this.prog.loc("u_colour"), STROKE);
    this.selectBoundary(this.r);
    this.stage("boundary selection");
    gl.bindVertexArray(this.boundary.vao);
    gl.uniform2f(this.prog.loc("u_shift"), 0, 0);
    gl.drawElements(gl.LINES, 2 * this.nBoundary, gl.UNSIGNED_INT, 0);
    this.stage("boundary lines");
    gl.bindVertexArray(null);
    this.drawn = performance.now();
    if (this.onDrawn) this.onDrawn();
  }

  // -- basemap (Web Mercator raster tiles; silent fallback to the plain background)
  drawTiles() {
    const c = this.tiles, ctx = c.getContext("2d");
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, c.width, c.height);
    if (this.basemapState === "off" || this.basemapState === "failed") return;
    if (this.basemapState === "trying") { this.probe(); return; }
    const v = this.view, W = 2 * Math.PI * 6378137.0, half = W / 2;
    const z = Math.max(0, Math.min(19, Math.round(Math.log2((v.scale * W) / 256))));
    const nt = 2 ** z, size = W / nt;
    const [x0, y1] = this.toWorld(0, 0), [x1, y0] = this.toWorld(this.w, this.h);
    const tx0 = Math.floor((x0 + half) / size), tx1 = Math.floor((x1 + half) / size);
    const ty0 = Math.floor((half - y1) / size), ty1 = Math.floor((half - y0) / size);
    if ((tx1 - tx0 + 1) * (ty1 - ty0 + 1) > 64) return;
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    for (let ty = Math.max(0, ty0); ty <= Math.min(nt - 1, ty1); ty++) {
      for (let tx = tx0; tx <= tx1; tx++) {
        const img = this.tile(z, ((tx % nt) + nt) % nt, ty);
        if (!img || !img.complete || !img.naturalWidth) continue;
        const wx = tx * size - half, wy = half - ty * size;
        const px = (wx - v.cx) * v.scale + this.w / 2, py = (v.cy - wy) * v.scale + this.h / 2;
        ctx.drawImage(img, px, py, size * v.scale + 0.5, size * v.scale + 0.5);
      }
    }
  }

  probe() {
    // one tile first: when it cannot be had, no other tile is asked for
    this.basemapState = "probing";
    const img = this.tile(0, 0, 0);
    img.addEventListener("load", () => { this.basemapState = "on"; this.draw(); this.onBasemap?.(); });
    img.addEventListener("error", () => { this.basemapState = "failed"; this.onBasemap?.(); });
  }

  tile(z, x, y) {
    const key = `${z}/${x}/${y}`;
    let img = this.tileCache.get(key);
    if (!img) {
      if (this.tileCache.size > 400) this.tileCache.clear();
      img = new Image();
      img.crossOrigin = "anonymous";
      img.onload = () => this.draw();
      img.src = this.spec.basemap.replace("{z}", z).replace("{x}", x).replace("{y}", y)
        .replace("{s}", "abc"[(x + y) % 3]);
      this.tileCache.set(key, img);
    }
    return img;
  }
}

// -- the spectrum plot ------------------------------------------------------
class Spectrum {
  constructor(box, onPick) {
    this.box = box;
    this.canvas = document.createElement("canvas");
    box.append(this.canvas);
    this.data = null;
    this.mu = 1;
    this.canvas.addEventListener("click", (e) => {
      if (!this.axes) return;
      const r = this.canvas.getBoundingClientRect();
      const mu = this.axes.xinv(e.clientX - r.left);
      if (mu > 0 && Number.isFinite(mu)) onPick(mu);
    });
  }

  draw(data, range) {
    this.data = data || null;
    const c = this.canvas, dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, this.box.clientWidth), h = Math.max(1, this.box.clientHeight);
    c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
    const ctx = c.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    ctx.font = "11px system-ui,sans-serif";
    const L = 44, R = 8, T = 22, B = 30;
    const [lo, hi] = range;
    const x = (mu) => L + ((Math.log(mu) - Math.log(lo)) / (Math.log(hi) - Math.log(lo))) * (w - L - R);
    const xinv = (px) => Math.exp(Math.log(lo) + ((px - L) / (w - L - R)) * (Math.log(hi) - Math.log(lo)));
    const d = this.data;
    let top = 1;
    if (d) for (const k in NAMES) for (const v of d[k] || []) top = Math.max(top, v);
    const ly = (v) => Math.log10(Math.max(v, 0.8));
    const y = (v) => T + (1 - (ly(v) - ly(0.8)) / (ly(top * 1.3) - ly(0.8))) * (h - T - B);
    this.axes = { xinv };
    ctx.strokeStyle = "#999"; ctx.lineWidth = 1;
    ctx.strokeRect(L, T, w - L - R, h - T - B);
    ctx.fillStyle = "#333";
    ctx.fillText("spectrum: counts against μ (log-log)", L, 14);
    for (const t of [0.5, 0.7, 1, 1.5, 2, 3, 5, 10, 20, 50, 100]) {
      if (t < lo || t > hi) continue;
      ctx.fillText(String(t), x(t) - 6, h - B + 13);
    }
    ctx.fillText("μ", w - R - 10, h - 4);
    for (let e = 0; 10 ** e <= top * 1.3; e++) ctx.fillText(e < 4 ? String(10 ** e) : `1e${e}`, 4, y(10 ** e) + 4);
    if (d) {
      ctx.save();
      ctx.beginPath(); ctx.rect(L, T, w - L - R, h - T - B); ctx.clip();
      for (const k in NAMES) {
        const vals = d[k]; if (!vals) continue;
        ctx.strokeStyle = COLOURS[k]; ctx.lineWidth = 1.6;
        ctx.beginPath();
        for (let i = 0; i < d.mu.length; i++) {
          const px = x(d.mu[i]), py = y(vals[i]);
          if (i === 0) ctx.moveTo(px, py);
          else { ctx.lineTo(px, y(vals[i - 1])); ctx.lineTo(px, py); }
        }
        ctx.lineTo(w - R, y(vals[vals.length - 1]));
        ctx.stroke();
      }
      ctx.restore();
      let ly0 = T + 12;
      for (const k in NAMES) {
        ctx.fillStyle = COLOURS[k]; ctx.fillRect(w - R - 130, ly0 - 8, 10, 3);
        ctx.fillStyle = "#333"; ctx.fillText(NAMES[k], w - R - 116, ly0 - 4); ly0 += 13;
      }
    } else {
      ctx.fillStyle = "#777"; ctx.fillText("computing the spectrum…", L + 10, T + 20);
    }
    for (const [name, v, dash] of this.marks || []) {
      if (!(v >= lo && v <= hi)) continue;
      ctx.strokeStyle = "#555"; ctx.setLineDash(dash); ctx.beginPath();
      ctx.moveTo(x(v), T); ctx.lineTo(x(v), h - B); ctx.stroke(); ctx.setLineDash([]);
      ctx.fillStyle = "#555"; ctx.fillText(name, x(v) + 3, h - B - 4 - (dash.length ? dash[0] * 3 : 0));
    }
    const m = Math.min(Math.max(this.mu, lo), hi);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(x(m), T); ctx.lineTo(x(m), h - B); ctx.stroke();
  }
}

// -- the panel ----------------------------------------------------------------
function el(tag, attrs = {}, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v; else if (k === "text") e.textContent = v; else e.setAttribute(k, v);
  }
  e.append(...kids);
  return e;
}

// The diagram's arrays (tens of MB at a million points) are not in the notebook
// widget's state: anywidget gives a model 2 s to initialise, and a state that
// big, arriving on a busy machine, can take longer; the model then drops every
// later message (slider counts, spectrum) without a word.  The view asks the
// kernel for them once it exists.  The saved page has them in its model.
const ARRAYS = ["xy", "tri", "face_rank", "across", "thresholds"];

function render({ model, el: root }) {
  const size = (v) => (v == null ? 0 : (v.byteLength !== undefined ? v.byteLength : 0));
  if (model.local || ARRAYS.every((k) => size(model.get(k)) > 0)) {
    return build(model, root, (k) => model.get(k));
  }
  const wait = el("div", { class: "soid-wait", text: "soid: receiving the diagram from the kernel…" });
  root.append(wait);
  let cleanup = null;
  const onMsg = (msg, buffers) => {
    if (!msg || !Array.isArray(msg.arrays)) return;
    model.off("msg:custom", onMsg);
    wait.remove();
    const got = Object.fromEntries(msg.arrays.map((k, i) => [k, buffers[i]]));
    cleanup = build(model, root, (k) => got[k]);
  };
  model.on("msg:custom", onMsg);
  model.send({ want: "arrays" });
  return () => { model.off("msg:custom", onMsg); if (cleanup) cleanup(); };
}

function build(model, root, array) {
  const spec = model.get("spec");
  if (!document.getElementById("soid-x-css")) {
    document.head.append(el("style", { id: "soid-x-css", text: CSS }));
  }
  const thresholds = typed(array("thresholds"), Float64Array);
  const STEPS = 1000;
  let range = model.get("mu_range");
  const lmu = (p) => Math.exp(Math.log(range[0]) + (p / STEPS) * (Math.log(range[1]) - Math.log(range[0])));
  const pos = (mu) => Math.round(((Math.log(mu) - Math.log(range[0])) / (Math.log(range[1]) - Math.log(range[0]))) * STEPS);

  const slider = el("input", { type: "range", min: "0", max: String(STEPS), step: "1",
                               "aria-label": "mu (log scale)", class: "soid-slider" });
  const box = el("input", { type: "number", step: "any", min: "0", class: "soid-mu",
                            "aria-label": "exact mu" });
  const btn = (name, text, title) => el("button", { class: `soid-${name}`, title, text });
  const prev = btn("prev", "◀ previous change", "where the previous topology begins");
  const next = btn("next", "next change ▶", "the next mu where the topology changes");
  const crit = btn("critical", `critical ${spec.critical_mu.toPrecision(4)}`, "smallest mu covering every point");
  // the paper's rule (the spectrum's paper_mu): on this mu axis always, where
  // mu="auto" decides by another rule when the paper's stops late
  const auto = btn("auto", `paper μ ${spec.auto_mu.toPrecision(4)}`,
                   "the paper's automatic mu: the first regular mu >= 1 (no free edge, " +
                   "no non-manifold or uncovered point); mu='auto' is this one where it stops early");
  const groupSel = el("select", { class: "soid-group", "aria-label": "zoom to group" });
  groupSel.append(el("option", { value: "-1", text: spec.groups.length > 1 ? "all groups" : "whole layer" }));
  spec.groups.forEach((g, i) => { if (spec.groups.length > 1) groupSel.append(el("option", { value: String(i), text: g.label })); });
  const info = el("div", { class: "counts soid-counts" });
  const mapBox = el("div", { class: "map soid-map" });
  const specBox = el("div", { class: "spec soid-spectrum" });
  const note = el("div", { class: "note" });
  mapBox.append(note);
  const panel = el("div", { class: "soid-x" },
    el("div", { class: "row" }, el("span", { text: "μ" }), slider, el("span", { text: "exact μ" }), box),
    el("div", { class: "row" }, prev, next, crit, auto, groupSel),
    info, el("div", { class: "panes" }, mapBox, specBox));
  root.append(panel);

  const map = new MapView(mapBox, spec);
  mapBox.insertBefore(note, null);
  const spectrum = new Spectrum(specBox, (mu) => setMu(mu, true));
  spectrum.marks = [["critical", spec.critical_mu, [2, 2]], ["paper", spec.auto_mu, [5, 3]]];

  // geometry: each edge once with the ranks of its two faces, sorted by the
  // lower one (the boundary at rank r lies in a prefix)
  const xy = typed(array("xy"), Float32Array);
  const tri = typed(array("tri"), Uint32Array);
  const rank = typed(array("face_rank"), Uint32Array);
  const across = typed(array("across"), Int32Array);
  const m = rank.length;
  let ne = 0;
  for (let f = 0; f < m; f++) {
    for (let k = 0; k < 3; k++) { const t = across[3 * f + k]; if (t < 0 || t > f) ne++; }
  }
  const ev = new Uint32Array(2 * ne), elo = new Uint32Array(ne), ehi = new Uint32Array(ne);
  for (let f = 0, e = 0; f < m; f++) {  // from the lower face of the two
    for (let k = 0; k < 3; k++) {
      const t = across[3 * f + k];
      if (t >= 0 && t < f) continue;
      ev[2 * e] = tri[3 * f + k]; ev[2 * e + 1] = tri[3 * f + ((k + 1) % 3)];
      const a = rank[f], b = t < 0 ? NONE : rank[t];
      elo[e] = Math.min(a, b); ehi[e] = Math.max(a, b);
      e++;
    }
  }
  // a counting sort by the lower rank (at most len(thresholds), a face never
  // kept): linear, where a comparison sort of 3M edges took 3 s
  const top = thresholds.length + 1, start = new Uint32Array(top + 1);
  for (let e = 0; e < ne; e++) start[elo[e] + 1]++;
  for (let i = 0; i < top; i++) start[i + 1] += start[i];
  const eo = new Uint32Array(ne);
  for (let e = 0; e < ne; e++) eo[start[elo[e]]++] = e;
  const edges = { v: new Uint32Array(2 * ne), lo: new Uint32Array(ne), hi: new Uint32Array(ne) };
  for (let j = 0; j < ne; j++) {
    const e = eo[j];
    edges.v[2 * j] = ev[2 * e]; edges.v[2 * j + 1] = ev[2 * e + 1];
    edges.lo[j] = elo[e]; edges.hi[j] = ehi[e];
  }
  const n = xy.length / 2;
  const order = new Uint32Array(n);  // a shuffled order: any prefix is a uniform sample
  for (let i = 0; i < n; i++) order[i] = i;
  let seed = 12345;
  for (let i = n - 1; i > 0; i--) {
    seed = (Math.imul(seed, 1103515245) + 12345) >>> 0;
    const j = seed % (i + 1);
    const t = order[i]; order[i] = order[j]; order[j] = t;
  }
  map.setData(xy, tri, rank, edges, order);

  let mu = model.get("mu");

  function showCounts() {
    const c = model.get("counts") || {};
    const at = c.mu;
    let head = `μ = ${Number(mu).toPrecision(6)}`;
    if (at !== undefined && at !== mu) {
      // the page: the computed mu at or below; the notebook: the kernel is still computing
      const why = model.local ? "the nearest computed" : "the kernel is computing this μ's";
      head += ` (counts at μ = ${Number(at).toPrecision(6)}, ${why})`;
    }
    info.innerHTML = "";
    info.append(el("span", { text: head }));
    for (const k in NAMES) {
      if (c[k] === undefined) continue;
      info.append(el("b", { text: String(c[k]) }), el("span", { text: ` ${NAMES[k]}` }));
    }
  }

  function showNote() {
    const bm = map.basemapState;
    const base = spec.basemap ? (bm === "on" ? spec.attribution : (bm === "failed" ? "basemap unreachable: plain background" : "")) : "";
    const pts = map.pointsDrawn !== undefined && map.pointsDrawn < map.nPoints
      ? `${map.pointsDrawn.toLocaleString()} of ${map.nPoints.toLocaleString()} points drawn · ` : "";
    note.textContent = `${pts}${spec.crs_label}${base ? " · " + base : ""}`;
  }
  map.onBasemap = showNote;
  map.onDrawn = showNote;

  function setMu(value, push) {
    if (!(value > 0) || !Number.isFinite(value)) return;
    mu = value;
    slider.value = String(Math.min(STEPS, Math.max(0, pos(mu))));
    if (document.activeElement !== box) box.value = String(mu);
    map.r = upperBound(thresholds, mu);
    map.draw();
    spectrum.mu = mu;
    spectrum.draw(model.get("spectrum"), range);
    if (push) {
      // to the kernel for its counts; while it computes, ipywidgets keeps only the
      // latest of the moves made meanwhile (one update in flight, one pending)
      model.set("mu", mu);
      model.save_changes();
    }
    showCounts();
  }


  slider.addEventListener("input", () => setMu(lmu(Number(slider.value)), true));
  box.addEventListener("change", () => setMu(Number(box.value), true));
  const jump = (what) => model.send({ jump: what });
  prev.addEventListener("click", () => jump("prev"));
  next.addEventListener("click", () => jump("next"));
  crit.addEventListener("click", () => setMu(spec.critical_mu, true));
  auto.addEventListener("click", () => setMu(spec.auto_mu, true));
  groupSel.addEventListener("change", () => {
    const i = Number(groupSel.value);
    map.fit(i < 0 ? spec.bounds : spec.groups[i].bounds);
  });

  // pan and zoom
  let drag = null;
  mapBox.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, cx: map.view.cx, cy: map.view.cy };
    map.dragging = true;
    mapBox.setPointerCapture(e.pointerId);
    mapBox.style.cursor = "grabbing";
  });
  mapBox.addEventListener("pointermove", (e) => {
    if (!drag) return;
    map.view.cx = drag.cx - (e.clientX - drag.x) / map.view.scale;
    map.view.cy = drag.cy + (e.clientY - drag.y) / map.view.scale;
    map.draw();
  });
  const end = () => {
    drag = null; mapBox.style.cursor = "";
    if (map.dragging) { map.dragging = false; map.draw(); }  // the layers for the new view
  };
  mapBox.addEventListener("pointerup", end);
  mapBox.addEventListener("pointercancel", end);
  mapBox.addEventListener("wheel", (e) => {
    e.preventDefault();
    const r = mapBox.getBoundingClientRect();
    const px = e.clientX - r.left, py = e.clientY - r.top;
    const [wx, wy] = map.toWorld(px, py);
    const f = Math.exp(-e.deltaY * (e.deltaMode === 1 ? 0.05 : 0.0015));
    map.view.scale *= f;
    map.view.cx = wx - (px - map.w / 2) / map.view.scale;
    map.view.cy = wy + (py - map.h / 2) / map.view.scale;
    map.draw();
  }, { passive: false });
  mapBox.addEventListener("dblclick", (e) => {
    const r = mapBox.getBoundingClientRect();
    const [wx, wy] = map.toWorld(e.clientX - r.left, e.clientY - r.top);
    map.view.cx = wx; map.view.cy = wy; map.view.scale *= 2; map.draw();
  });

  const onMu = () => setMu(model.get("mu"), false);
  const onCounts = () => showCounts();
  const onSpectrum = () => spectrum.draw(model.get("spectrum"), range);
  const onRange = () => { range = model.get("mu_range"); setMu(mu, false); };
  model.on("change:mu", onMu);
  model.on("change:counts", onCounts);
  model.on("change:spectrum", onSpectrum);
  model.on("change:mu_range", onRange);
  const ro = new ResizeObserver(() => { map.draw(); spectrum.draw(model.get("spectrum"), range); });
  ro.observe(panel);

  // for tests and scripts: the state the page shows (the picture is in the canvases)
  const api = {
    get mu() { return mu; }, get rank() { return map.r; }, get range() { return range.slice(); },
    setMu: (v) => setMu(v, true), fitWorld: (b) => map.fit(b),
    view: () => ({ ...map.view, w: map.w, h: map.h, origin: spec.origin }),
    // the layers' cost and the pan shift of the last frame (device pixels)
    layers: () => ({ ms: map.layerMs, offset: map.offset.slice() }),
    shiftPansAbove: (ms) => { map.slowLayersMs = ms; },
    drawn: () => map.drawn, basemap: () => map.basemapState,
    // per-stage ms of the last frame (GPU waited for at each): on for timings only
    profile: (on) => { map.stages = on ? (map.stages || {}) : null; return map.stages; },
    boundaryEdges: () => map.nBoundary,
    hasSpectrum: () => !!model.get("spectrum"),
    finish: () => {  // wait for the GPU (a one-pixel read), for timings
      map.gl.readPixels(0, 0, 1, 1, map.gl.RGBA, map.gl.UNSIGNED_BYTE, new Uint8Array(4));
      return performance.now();
    },
  };
  root.soid = api;
  window.soidExplorers = (window.soidExplorers || []).concat([api]);

  requestAnimationFrame(() => { map.fit(spec.bounds); setMu(mu, false); });
  return () => {
    model.off("change:mu", onMu); model.off("change:counts", onCounts);
    model.off("change:spectrum", onSpectrum); model.off("change:mu_range", onRange);
    ro.disconnect();
    // a view gone (its cell run again, its output cleared) leaves the list of live ones
    window.soidExplorers = (window.soidExplorers || []).filter((a) => a !== api);
  };
}

export default { render };
