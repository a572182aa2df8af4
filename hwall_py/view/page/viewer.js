// hwall view's page: the scene from the viewer's websocket (hwall_py/view/web.py has the wire
// format), drawn by three.js only when something changed (a message moved a node, the camera
// moved, the window changed size), and the panel's rows as plain HTML.
(() => {
  'use strict';
  // The page's start, for bench/viewer_draw.py: performance marks hwall:open (the websocket),
  // hwall:scene (the meshes and the table received), hwall:script (this file runs: three.js
  // is loaded), hwall:frame (the first frame drawn).
  performance.mark('hwall:script');
  const params = new URLSearchParams(location.search);
  const view = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({antialias: params.get('antialias') === '1', stencil: false,
                                            preserveDrawingBuffer: params.get('preserve') === '1'});
  renderer.setPixelRatio(params.has('dpr') ? parseFloat(params.get('dpr')) : window.devicePixelRatio);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf2f2f2);
  const camera = new THREE.PerspectiveCamera(50, 1, 0.05, 100);
  camera.up.set(0, 0, 1);  // the room's z is up
  camera.position.set(3.2, -2.6, 2.4);  // the rig and the user's side (+x of the base)
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.target.set(0.6, 0.0, 0.9);
  controls.update();
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const sun = new THREE.DirectionalLight(0xffffff, 0.65);
  sun.position.set(2, -3, 5);
  scene.add(sun);

  const byName = new Map(), byId = new Map();
  // For the tests and bench/viewer.py: the scene, its nodes by name, frames drawn.
  const hook = window.__hwallView = {scene, camera, renderer, byName, frames: 0, messages: 0, connected: false};

  let queued = false, ackAfterRender = false;
  function render() {
    queued = false;
    renderer.render(scene, camera);
    if (ackAfterRender) {  // the server holds (and merges) the next batch until this
      ackAfterRender = false;
      send({t: 'ack'});
    }
    if (hook.frames === 0) performance.mark('hwall:frame');
    hook.frames += 1;
  }
  function requestRender() {
    if (!queued) { queued = true; requestAnimationFrame(render); }
  }
  controls.addEventListener('change', requestRender);
  function resize() {
    const w = view.clientWidth, h = view.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    requestRender();
  }
  window.addEventListener('resize', resize);
  resize();

  // ---- the scene's nodes: a group per name (its pose, its visibility), its drawable inside ----
  function group(name) {
    let g = byName.get(name);
    if (g) return g;
    g = new THREE.Group();
    g.name = name;
    byName.set(name, g);
    const cut = name.lastIndexOf('/');
    (cut > 0 ? group(name.slice(0, cut)) : scene).add(g);
    return g;
  }
  function setDrawable(g, obj) {
    const old = g.userData.drawable;
    if (old) {
      g.remove(old);
      old.geometry.dispose();
      old.material.dispose();
    }
    g.userData.drawable = obj;
    if (obj) g.add(obj);
  }
  function colour(c) { return new THREE.Color(c[0] / 255, c[1] / 255, c[2] / 255); }
  function surface(spec) {
    const opacity = spec.o === undefined ? 1 : spec.o;
    return new THREE.MeshLambertMaterial({color: colour(spec.c), transparent: opacity < 1, opacity,
                                          depthWrite: opacity >= 1, side: THREE.DoubleSide});
  }
  function flat(geometry) {  // flat shading: one normal per face
    const g = geometry.index ? geometry.toNonIndexed() : geometry;
    g.computeVertexNormals();
    return g;
  }
  function drawable(spec) {
    switch (spec.k) {
      case 'frame': case 'mesh': return null;  // a mesh's triangles come as binary
      case 'box': return new THREE.Mesh(flat(new THREE.BoxBufferGeometry(spec.d[0], spec.d[1], spec.d[2])),
                                        surface(spec));
      case 'sphere': {
        const geometry = new THREE.IcosahedronBufferGeometry(spec.r, spec.detail);
        if (spec.wire) return new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({color: colour(spec.c),
                                                                                     wireframe: true}));
        return new THREE.Mesh(flat(geometry), surface(spec));
      }
      case 'cylinder': {
        const geometry = new THREE.CylinderBufferGeometry(spec.r, spec.r, spec.h, 12);
        geometry.rotateX(Math.PI / 2);  // three's cylinders stand on y; ours on z
        return new THREE.Mesh(geometry, surface(spec));
      }
      case 'points': {
        const geometry = new THREE.BufferGeometry();
        geometry.setAttribute('position', new THREE.Float32BufferAttribute(spec.p, 3));
        return new THREE.Points(geometry, new THREE.PointsMaterial({color: colour(spec.c), size: spec.size}));
      }
      case 'grid': {
        const grid = new THREE.GridHelper(spec.size, spec.cells, 0x999999, 0xcccccc);
        grid.rotation.x = Math.PI / 2;  // three's grid lies in xz; ours in xy
        return grid;
      }
      default: console.warn('hwall view: unknown node kind', spec.k); return null;
    }
  }
  function applyMeshes(buffer) {
    const n = new DataView(buffer).getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, n)));
    const base = 4 + n + ((4 - (4 + n) % 4) % 4);
    for (const m of header.meshes) {
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(buffer, base + m.v[0], 3 * m.v[1]), 3));
      geometry.setIndex(new THREE.BufferAttribute(new Uint32Array(buffer, base + m.f[0], 3 * m.f[1]), 1));
      const g = group(m.name);
      byId.set(String(m.id), g);
      setDrawable(g, new THREE.Mesh(flat(geometry), surface(m)));
    }
  }
  function applyScene(message) {
    for (const [id, spec] of Object.entries(message.add || {})) {
      const g = group(spec.n);
      byId.set(id, g);
      if (spec.k !== 'mesh') setDrawable(g, drawable(spec));
    }
    for (const [id, p] of Object.entries(message.pose || {})) {
      const g = byId.get(id);
      if (!g) continue;
      g.position.set(p[0], p[1], p[2]);
      g.quaternion.set(p[4], p[5], p[6], p[3]);  // three's (x, y, z, w) of our (w, x, y, z)
    }
    for (const [id, v] of Object.entries(message.vis || {})) {
      const g = byId.get(id);
      if (g) g.visible = v;
    }
  }

  // ---- the panel ---------------------------------------------------------------------------
  const rows = new Map();  // control id -> {spec, element, value}
  const folders = new Map();
  let ws = null;
  function send(message) { if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(message)); }
  function container(folder) {
    const root = document.getElementById('controls');
    if (!folder) return root;
    let f = folders.get(folder);
    if (!f) {
      f = document.createElement('fieldset');
      const legend = document.createElement('legend');
      legend.textContent = folder;
      f.appendChild(legend);
      root.appendChild(f);
      folders.set(folder, f);
    }
    return f;
  }
  function makeControl(id, spec) {
    const row = document.createElement('div');
    row.className = 'row';
    const label = document.createElement('label');
    label.textContent = spec.label;
    let input = null, value = null;
    if (spec.kind === 'text') {
      row.appendChild(label);
      value = document.createElement('span');
      value.className = 'value';
      row.appendChild(value);
    } else if (spec.kind === 'button') {
      input = document.createElement('button');
      input.addEventListener('click', () => send({t: 'click', id: Number(id)}));
      row.appendChild(input);
    } else if (spec.kind === 'slider') {
      row.appendChild(label);
      input = document.createElement('input');
      input.type = 'range';
      input.min = spec.min; input.max = spec.max; input.step = spec.step;
      input.addEventListener('input', () => {
        value.textContent = Number(input.value).toFixed(2);
        send({t: 'value', id: Number(id), value: Number(input.value)});
      });
      value = document.createElement('span');
      value.className = 'value';
      row.appendChild(input);
      row.appendChild(value);
    } else if (spec.kind === 'dropdown') {
      row.appendChild(label);
      input = document.createElement('select');
      for (const o of spec.options) {
        const option = document.createElement('option');
        option.value = option.textContent = o;
        input.appendChild(option);
      }
      input.addEventListener('change', () => send({t: 'value', id: Number(id), value: input.value}));
      row.appendChild(input);
    }
    container(spec.folder).appendChild(row);
    return {spec, input, value};
  }
  function showControl(r) {
    const s = r.spec;
    if (s.kind === 'text') { if (r.value.textContent !== s.value) r.value.textContent = s.value; }
    else if (s.kind === 'button') r.input.textContent = s.label;
    else if (s.kind === 'slider') {
      if (document.activeElement !== r.input) r.input.value = s.value;  // not under the user's drag
      r.value.textContent = Number(s.value).toFixed(2);
    } else if (s.kind === 'dropdown') r.input.value = s.value;
  }
  function applyPanel(message) {
    for (const [id, spec] of Object.entries(message.ctl || {})) {
      let r = rows.get(id);
      if (!r) { r = makeControl(id, spec); rows.set(id, r); }
      r.spec = spec;
      showControl(r);
    }
    for (const [id, changes] of Object.entries(message.set || {})) {
      const r = rows.get(id);
      if (!r) continue;
      Object.assign(r.spec, changes);
      showControl(r);
    }
  }

  // ---- the connection ----------------------------------------------------------------------
  const connection = document.getElementById('connection');
  function connect() {
    const early = window.__hwallEarly;  // index.html's, opened while three.js loaded
    window.__hwallEarly = null;
    if (early) ws = early.ws;
    else {
      ws = new WebSocket(`ws://${location.host}/ws`);
      ws.binaryType = 'arraybuffer';
    }
    ws.onopen = () => { hook.connected = true; connection.textContent = `connected to ${location.host}`; };
    ws.onmessage = (event) => {
      hook.messages += 1;
      if (typeof event.data !== 'string') {
        applyMeshes(event.data);
        requestRender();
        return;
      }
      const message = JSON.parse(event.data);
      if (message.add || message.pose || message.vis) {
        applyScene(message);
        ackAfterRender = true;
        requestRender();
      }
      if (message.ctl || message.set) applyPanel(message);
      if (!ackAfterRender) send({t: 'ack'});
    };
    ws.onclose = () => {
      hook.connected = false;
      connection.textContent = 'disconnected from the viewer; trying again';
      setTimeout(connect, 2000);
    };
    if (early) {
      if (early.open || ws.readyState === WebSocket.OPEN) ws.onopen();
      for (const event of early.messages) ws.onmessage(event);
      if (ws.readyState === WebSocket.CLOSED) ws.onclose();
    }
  }
  connect();
})();
