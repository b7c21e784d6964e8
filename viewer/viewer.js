// The page `svkit view` writes: reads the scene that svkit embedded in the
// <script id="svkit-scene"> element (geometry as base64 little-endian typed
// arrays, colours computed by svkit's render colour code, legends, camera,
// report) and draws it with three.js. Bundled with three.js into one classic
// script at build time (viewer/embed.mjs), so the page needs no network and
// no server.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const status = document.getElementById('svkit-status');

function fail(message) {
  status.dataset.state = 'error';
  status.dataset.errors = String(Number(status.dataset.errors || 0) + 1);
  status.textContent = 'error: ' + message;
}
window.addEventListener('error', (e) => fail(e.message));
// three.js reports WebGL and shader failures on the console: count them as errors too.
const consoleError = console.error.bind(console);
console.error = (...args) => { fail(args.map(String).join(' ')); consoleError(...args); };
window.addEventListener('unhandledrejection', (e) => fail(String(e.reason)));

function bytes(b64) {
  const text = atob(b64);
  const out = new Uint8Array(text.length);
  for (let i = 0; i < text.length; ++i) out[i] = text.charCodeAt(i);
  return out;
}
const floats = (b64) => new Float32Array(bytes(b64).buffer);
const uints = (b64) => new Uint32Array(bytes(b64).buffer);
const rgbCss = (c) => `rgb(${c[0]},${c[1]},${c[2]})`;
const count = (n) => Number(n).toLocaleString('en-US');
const short = (x) => String(Number(x.toPrecision(5)));

function element(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

const scene = JSON.parse(document.getElementById('svkit-scene').textContent);
if (location.hash.includes('noui')) document.body.classList.add('noui');

// Colours are svkit's bytes: no colour-space conversion anywhere, so a point
// on screen has exactly the colour `svkit render` gives it.
THREE.ColorManagement.enabled = false;
const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });  // no multisampling: every point pixel keeps its exact colour
renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.setClearColor(new THREE.Color(...scene.background.map((v) => v / 255)));
renderer.info.autoReset = true;
document.getElementById('svkit-canvas').append(renderer.domElement);

const world = new THREE.Scene();
const cam = scene.camera;
const camera = new THREE.PerspectiveCamera(cam.fov_deg, window.innerWidth / window.innerHeight, 1e-4, 1e4);
camera.up.set(...cam.up);
camera.position.set(...cam.eye);
const span = Math.hypot(cam.eye[0] - cam.target[0], cam.eye[1] - cam.target[1], cam.eye[2] - cam.target[2]);
camera.near = span / 1000;
camera.far = span * 100;
camera.updateProjectionMatrix();
world.add(camera);
// Light as svkit render lights: an ambient share, the rest from above-left
// behind the camera (three.js's Lambert divides by pi, so intensities carry it).
world.add(new THREE.AmbientLight(0xffffff, Math.PI * scene.ambient));
const headlight = new THREE.DirectionalLight(0xffffff, Math.PI * (1 - scene.ambient));
headlight.position.set(-1, 1, 1);
camera.add(headlight);
camera.add(headlight.target);
headlight.target.position.set(0, 0, -1);

const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(...cam.target);
controls.update();

// ---- layers ------------------------------------------------------------------

const pointSize = { px: scene.point_size_px };
const layers = scene.layers.map((data) => {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(floats(data.positions), 3));
  const colorings = {};
  for (const [by, c] of Object.entries(data.colorings))
    colorings[by] = { legend: c.legend, colors: c.colors ? new THREE.BufferAttribute(bytes(c.colors), 3, true) : null };
  const layer = { data, geometry, colorings, objects: [], visible: true, mode: 'surface' };
  if (data.kind === 'mesh') {
    geometry.setIndex(new THREE.BufferAttribute(uints(data.indices), 1));
    geometry.computeVertexNormals();
    layer.surface = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({
      side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 }));
    layer.wire = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({
      color: new THREE.Color(...scene.wire_color.map((v) => v / 255)), wireframe: true }));
    layer.objects.push(layer.surface, layer.wire);
    layer.defaultColor = scene.mesh_color;
  } else {
    layer.points = new THREE.Points(geometry, new THREE.PointsMaterial({ size: pointSize.px, sizeAttenuation: false }));
    layer.objects.push(layer.points);
    layer.defaultColor = scene.point_color;
  }
  for (const o of layer.objects) {
    o.frustumCulled = false;  // the drawn counts below are then the whole layer
    world.add(o);
  }
  return layer;
});

function applyVisibility() {
  for (const l of layers) {
    if (l.points) l.points.visible = l.visible;
    if (l.surface) {
      l.surface.visible = l.visible && l.mode !== 'wireframe';
      l.wire.visible = l.visible && l.mode !== 'surface';
    }
  }
}

function applyColoring(by) {
  for (const l of layers) {
    const c = l.colorings[by] || l.colorings.auto;
    const material = l.points ? l.points.material : l.surface.material;
    if (c && c.colors) {
      l.geometry.setAttribute('color', c.colors);
      material.vertexColors = true;
      material.color.setRGB(1, 1, 1);
    } else {
      l.geometry.deleteAttribute('color');
      material.vertexColors = false;
      material.color.setRGB(...l.defaultColor.map((v) => v / 255));
    }
    material.needsUpdate = true;
  }
  drawLegend(by);
}

// ---- panel -------------------------------------------------------------------

function drawLegend(by) {
  const box = document.getElementById('svkit-legend');
  box.replaceChildren();
  for (const l of layers) {
    const c = l.colorings[by];
    if (!c) {
      box.append(element('div', { class: 'note' }, `${l.data.name}: no ${by} (own colours)`));
      continue;
    }
    const legend = c.legend;
    if (!legend.title) continue;
    box.append(element('div', { class: 'legend-title' }, layers.length > 1 ? `${l.data.name}: ${legend.title}` : legend.title));
    if (legend.bar) {
      const stops = legend.bar_colors.map((rgb, i) => `${rgbCss(rgb)} ${(100 * i) / (legend.bar_colors.length - 1)}%`);
      box.append(element('div', { class: 'bar', style: `background: linear-gradient(to right, ${stops.join(', ')})` }));
      box.append(element('div', { class: 'bar-range' }, element('span', {}, legend.min.toPrecision(4)),
        element('span', {}, legend.max.toPrecision(4))));
    }
    const list = element('ul', { class: 'legend' });
    for (const e of legend.entries) {
      const swatch = element('span', { class: 'swatch' });
      if (e.color) swatch.style.background = rgbCss(e.color);
      else swatch.classList.add('empty');
      list.append(element('li', { 'data-color': e.color ? e.color.join(',') : '' }, swatch, e.text));
    }
    box.append(list);
  }
}

function buildPanel() {
  document.getElementById('svkit-title').textContent = scene.title;
  const layerBox = document.getElementById('svkit-layers');
  layers.forEach((l, i) => {
    const d = l.data;
    const what = d.kind === 'mesh' ? `${count(d.vertices_shown)} vertices, ${count(d.faces)} faces`
      : d.vertices_shown === d.vertices_total ? `${count(d.vertices_shown)} points`
      : `${count(d.vertices_shown)} of ${count(d.vertices_total)} points`;
    const box = element('input', { type: 'checkbox', id: `layer-${i}`, onchange: (e) => { l.visible = e.target.checked; applyVisibility(); draw(); } });
    box.checked = true;
    const row = element('div', { class: 'layer' }, box, element('label', { for: `layer-${i}` }, d.name), element('span', { class: 'note' }, ` ${what}`));
    if (l.surface) {
      const mode = element('select', { onchange: (e) => { l.mode = e.target.value; applyVisibility(); draw(); } });
      for (const m of ['surface', 'surface + wireframe', 'wireframe']) mode.append(element('option', { value: m.startsWith('surface +') ? 'both' : m }, m));
      row.append(' ', mode);
    }
    layerBox.append(row);
  });
  document.getElementById('svkit-budget').textContent = scene.points_total === 0 ? ''
    : scene.points_shown === scene.points_total
    ? `all ${count(scene.points_total)} points shown (budget ${count(scene.budget)})`
    : `${count(scene.points_shown)} of ${count(scene.points_total)} points shown: thinned to the budget of ${count(scene.budget)}, evenly in file order`;

  const select = document.getElementById('svkit-color-by');
  for (const by of scene.choices) select.append(element('option', { value: by }, by));
  select.value = scene.color_by;
  select.addEventListener('change', () => { applyColoring(select.value); draw(); });

  const size = document.getElementById('svkit-point-size');
  size.value = String(pointSize.px);
  size.addEventListener('input', () => {
    pointSize.px = Number(size.value);
    for (const l of layers) if (l.points) l.points.material.size = pointSize.px;
    document.getElementById('svkit-point-size-value').textContent = `${pointSize.px} px`;
    draw();
  });
  document.getElementById('svkit-point-size-value').textContent = `${pointSize.px} px`;

  const c = scene.camera;
  document.getElementById('svkit-camera').textContent =
    `${c.given ? 'as given' : c.lidar_frame ? 'LiDAR frame view' : 'box view'}, --eye ${c.eye_world.map(short).join(',')} --target ${c.target_world.map(short).join(',')}`;
  if (scene.report) {
    const rows = [];
    const walk = (v, key) => {
      if (v !== null && typeof v === 'object' && !Array.isArray(v)) for (const [k, x] of Object.entries(v)) walk(x, key ? `${key}.${k}` : k);
      else rows.push([key, Array.isArray(v) ? JSON.stringify(v).slice(0, 120) : String(v)]);
    };
    walk(scene.report, '');
    const table = element('table', {});
    for (const [k, v] of rows) table.append(element('tr', {}, element('td', {}, k), element('td', {}, v)));
    const report = document.getElementById('svkit-report');
    report.append(element('summary', {}, `report ${scene.report_name} (${rows.length} figures)`), table);
    report.hidden = false;
  }
}

// ---- drawing -----------------------------------------------------------------

function draw() {
  renderer.render(world, camera);
  const info = renderer.info.render;
  status.dataset.points = String(info.points);
  status.dataset.triangles = String(info.triangles);
  if (status.dataset.state !== 'error') {
    status.dataset.state = 'ok';
    status.textContent = `drawn: ${count(info.points)} points, ${count(info.triangles)} triangles`;
  }
}

window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  draw();
});
controls.addEventListener('change', draw);

buildPanel();
applyVisibility();
applyColoring(scene.color_by);
draw();
