// skyrelay replay: a 3-D scene of one run, driven by a timeline.
// The page embeds the run as JSON (<script id="run-data">) and three.js as
// the global SKY3 (assets/three-bundle.min.js); it needs no network.
// World frame: x east, y north, z up, metres, as in the simulator.
(function () {
  "use strict";
  const T = SKY3;
  const run = JSON.parse(document.getElementById("run-data").textContent);
  const scene = run.scene;
  const f = run.frames;
  const frameCount = f.t.length;
  const L = scene.sensors;

  const COLORS = {
    sensors: [0x1f77b4, 0x943ebd, 0x2ca02c, 0xff7f0e, 0x17aabe, 0x8c564b, 0xbcbd22, 0xe377c2, 0x5a5ac8, 0x7f7f7f],
    router: 0x141414,
    link: 0xe600c8,
    covered: 0x2ca02c,
    uncovered: 0xdc1414,
    obstacle: 0x7d7d7d,
    measured: 0x6ebe6e,
    current: 0xfab400,
    pending: 0xa5b9d7,
    guide: 0x005a5a,
  };
  const sensorColor = (i) => COLORS.sensors[i % COLORS.sensors.length];

  // ---- the page ----
  const $ = (id) => document.getElementById(id);
  const slider = $("timeline");
  slider.max = String(frameCount - 1);
  const speedSelect = $("speed");
  const playButton = $("play");
  $("title").textContent = `${scene.scenario}: ${L} sensor${L === 1 ? "" : "s"}, ${scene.router_controller} router`;
  $("decimation").textContent = run.decimation.every > 1
    ? `showing every ${run.decimation.every}th of ${run.decimation.rows} recorded rows`
    : `${run.decimation.rows} recorded rows`;

  // ---- three.js scene ----
  const lo = scene.workspace_min, hi = scene.workspace_max;
  const mid = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  const span = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  const view = $("view");
  let renderer;
  try {
    renderer = new T.WebGLRenderer({ antialias: true });
  } catch (e) {
    $("nogl").hidden = false;
    $("nogl").textContent = "This browser could not start WebGL, so the 3-D view is unavailable: " + e.message;
    renderer = null;
  }
  const world = new T.Scene();
  world.background = new T.Color(0xf4f5f7);
  const camera = new T.PerspectiveCamera(40, 1, span / 200, span * 50);
  camera.up.set(0, 0, 1);
  // Seen from the south-east and above, towards a point low in the box.
  const viewDir = new T.Vector3(0.75, -1.15, 1.05).normalize();
  const aim = new T.Vector3(mid[0], mid[1], lo[2] + 0.2 * (hi[2] - lo[2]));
  camera.position.copy(aim).addScaledVector(viewDir, 2 * span);
  world.add(new T.AmbientLight(0xffffff, 1.6));
  const sun = new T.DirectionalLight(0xffffff, 1.8);
  sun.position.set(mid[0] + span, mid[1] - 2 * span, lo[2] + 3 * span);
  world.add(sun);

  const ground = lo[2];
  const lift = span * 1e-3; // keeps ground drawings above the floor

  // Floor, grid and the workspace box.
  const floor = new T.Mesh(new T.BoxGeometry(hi[0] - lo[0], hi[1] - lo[1], lift), new T.MeshLambertMaterial({ color: 0xffffff }));
  floor.position.set(mid[0], mid[1], ground - lift / 2);
  world.add(floor);
  const gridStep = niceStep(Math.max(hi[0] - lo[0], hi[1] - lo[1]) / 8);
  const gridSize = Math.ceil(Math.max(hi[0] - lo[0], hi[1] - lo[1]) / gridStep) * gridStep;
  const grid = new T.GridHelper(gridSize, Math.round(gridSize / gridStep), 0xc8c8c8, 0xe2e2e2);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(mid[0], mid[1], ground + lift / 2);
  world.add(grid);
  $("grid-note").textContent = `grid squares ${gridStep} m`;
  const box = new T.LineSegments(
    new T.EdgesGeometry(new T.BoxGeometry(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2])),
    new T.LineBasicMaterial({ color: 0x9aa0a6 }));
  box.position.set(mid[0], mid[1], mid[2]);
  world.add(box);

  function niceStep(raw) {
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
    return 10 * p;
  }

  // A prism over its footprint's outline (computed by skyrelay: run.outlines).
  function prism(p, outline, color) {
    const shape = new T.Shape(outline.map(([x, y]) => new T.Vector2(x, y)));
    const geometry = new T.ExtrudeGeometry(shape, { depth: Math.max(p.height, lift), bevelEnabled: false });
    const material = new T.MeshLambertMaterial({ color });
    const mesh = new T.Mesh(geometry, material);
    mesh.position.z = ground;
    mesh.add(new T.LineSegments(new T.EdgesGeometry(geometry, 30), new T.LineBasicMaterial({ color: 0x3c3c3c })));
    world.add(mesh);
    return material;
  }
  scene.obstacles.forEach((o, j) => prism(o, run.outlines.obstacles[j], COLORS.obstacle));
  const targetMaterials = scene.targets.map((t, j) => prism(t, run.outlines.targets[j], COLORS.pending));

  // The base station: a mast with a box on top.
  const base = new T.Group();
  const mastHeight = 0.15 * (hi[2] - lo[2]);
  const mast = new T.Mesh(new T.CylinderGeometry(span * 0.004, span * 0.004, mastHeight, 8), new T.MeshLambertMaterial({ color: 0x000000 }));
  mast.rotation.x = Math.PI / 2;
  mast.position.z = mastHeight / 2;
  base.add(mast);
  const head = new T.Mesh(new T.BoxGeometry(span * 0.02, span * 0.02, span * 0.02), new T.MeshLambertMaterial({ color: 0x000000 }));
  head.position.z = mastHeight;
  base.add(head);
  base.position.set(scene.base_station[0], scene.base_station[1], scene.base_station[2]);
  world.add(base);
  const baseTop = new T.Vector3(scene.base_station[0], scene.base_station[1], scene.base_station[2] + mastHeight);

  // Sensors: body, heading cone, field-of-view sector, a ring when not
  // covered, and a line to the router coloured by coverage.
  const body = Math.max(scene.body_radius, span * 0.004);
  const sensors = [];
  for (let i = 0; i < L; i++) {
    const g = new T.Group();
    const color = sensorColor(i);
    const cyl = new T.Mesh(new T.CylinderGeometry(body, body, body * 1.2, 20), new T.MeshLambertMaterial({ color }));
    cyl.rotation.x = Math.PI / 2;
    cyl.position.z = body * 0.6;
    g.add(cyl);
    const nose = new T.Mesh(new T.ConeGeometry(body * 0.45, body * 1.6, 12), new T.MeshLambertMaterial({ color: 0x202020 }));
    nose.rotation.z = -Math.PI / 2;
    nose.position.set(body * 1.5, 0, body * 0.6);
    g.add(nose);
    const fov = new T.Mesh(
      new T.CircleGeometry(scene.fov_range, 24, -scene.fov_half_angle, 2 * scene.fov_half_angle),
      new T.MeshBasicMaterial({ color, transparent: true, opacity: 0.22, side: T.DoubleSide, depthWrite: false }));
    fov.position.z = 2 * lift;
    g.add(fov);
    const ring = new T.Mesh(new T.RingGeometry(body * 1.5, body * 2.0, 32),
      new T.MeshBasicMaterial({ color: COLORS.uncovered, side: T.DoubleSide }));
    ring.position.z = 3 * lift;
    g.add(ring);
    world.add(g);
    const linkGeometry = new T.BufferGeometry();
    linkGeometry.setAttribute("position", new T.BufferAttribute(new Float32Array(6), 3));
    const linkMaterial = new T.LineBasicMaterial({ color: COLORS.covered, transparent: true, opacity: 0.55 });
    const link = new T.Line(linkGeometry, linkMaterial);
    world.add(link);
    sensors.push({ group: g, ring, link, linkMaterial });
  }
  if (L > 50) sensors.forEach((s) => (s.link.visible = false)); // too many lines to read

  // Trails: every frame's position, drawn up to the current frame.
  function trail(xs, ys, zs, color, opacity) {
    const positions = new Float32Array(3 * frameCount);
    for (let k = 0; k < frameCount; k++) {
      positions[3 * k] = xs[k];
      positions[3 * k + 1] = ys[k];
      positions[3 * k + 2] = zs === null ? ground + 2 * lift : zs[k];
    }
    const geometry = new T.BufferGeometry();
    geometry.setAttribute("position", new T.BufferAttribute(positions, 3));
    const line = new T.Line(geometry, new T.LineBasicMaterial({ color, transparent: opacity < 1, opacity }));
    world.add(line);
    return geometry;
  }
  const trails = [];
  for (let i = 0; i < L; i++) trails.push(trail(f.sensors[i].x, f.sensors[i].y, null, sensorColor(i), 0.9));
  trails.push(trail(f.router[0], f.router[1], f.router[2], COLORS.router, 0.6));

  // The router: a cross with four rotors, its coverage disk on the ground,
  // a drop line to it, and the link to the base.
  const arm = Math.max(0.12, span * 0.03);
  const dark = new T.MeshLambertMaterial({ color: COLORS.router });
  function makeRouter(radius) {
    const body = new T.Group();
    for (const a of [Math.PI / 4, -Math.PI / 4]) {
      const bar = new T.Mesh(new T.BoxGeometry(2.2 * arm, arm * 0.12, arm * 0.08), dark);
      bar.rotation.z = a;
      body.add(bar);
    }
    for (const [sx, sy] of [[1, 1], [1, -1], [-1, 1], [-1, -1]]) {
      const rotor = new T.Mesh(new T.RingGeometry(arm * 0.28, arm * 0.38, 24), new T.MeshBasicMaterial({ color: COLORS.router, side: T.DoubleSide }));
      rotor.position.set(sx * arm * 0.78, sy * arm * 0.78, arm * 0.05);
      body.add(rotor);
    }
    world.add(body);
    const disk = new T.Mesh(new T.CircleGeometry(radius, 96),
      new T.MeshBasicMaterial({ color: 0x141414, transparent: true, opacity: 0.08, side: T.DoubleSide, depthWrite: false }));
    disk.position.z = ground + lift;
    world.add(disk);
    const edge = new T.Mesh(new T.RingGeometry(radius * 0.995, radius, 96),
      new T.MeshBasicMaterial({ color: 0x555555, side: T.DoubleSide }));
    edge.position.z = ground + 1.5 * lift;
    world.add(edge);
    return { body, disk, edge };
  }
  const net = scene.network || null;
  const routerParts = (net ? net.routers.map((r) => r.coverage_radius) : [scene.coverage_radius]).map(makeRouter);
  const router = routerParts[0].body, disk = routerParts[0].disk, diskEdge = routerParts[0].edge;
  // A network's links: one segment list redrawn each frame, coloured by
  // quality; blocked ones (line of sight) red.
  let linkLines = null;
  if (net) {
    const most = Math.max(1, ...f.links.map((ls) => ls.length));
    const geometry = new T.BufferGeometry();
    geometry.setAttribute("position", new T.BufferAttribute(new Float32Array(6 * most), 3));
    geometry.setAttribute("color", new T.BufferAttribute(new Float32Array(6 * most), 3));
    linkLines = new T.LineSegments(geometry, new T.LineBasicMaterial({ vertexColors: true }));
    world.add(linkLines);
    sensors.forEach((s) => (s.link.visible = false));
    for (let r = 1; r < f.routers.length; r++) trails.push(trail(f.routers[r][0], f.routers[r][1], f.routers[r][2], COLORS.router, 0.6));
  }
  function nodePosition(n, k) {
    if (n === 0) return baseTop;
    const K = f.routers.length;
    if (n <= K) return new T.Vector3(f.routers[n - 1][0][k], f.routers[n - 1][1][k], f.routers[n - 1][2][k]);
    const d = f.sensors[n - 1 - K];
    return new T.Vector3(d.x[k], d.y[k], ground + body);
  }
  function setLinks(k) {
    if (!linkLines) return;
    const pos = linkLines.geometry.attributes.position, col = linkLines.geometry.attributes.color;
    const links = f.links[k];
    const weak = new T.Color(0xd73c28), strong = new T.Color(0x14963c), blocked = new T.Color(0xdc1414);
    links.forEach(([a, b, w, cut], n) => {
      const pa = nodePosition(a, k), pb = nodePosition(b, k);
      pos.setXYZ(2 * n, pa.x, pa.y, pa.z);
      pos.setXYZ(2 * n + 1, pb.x, pb.y, pb.z);
      const c = cut ? blocked : net.path_loss ? weak.clone().lerp(strong, w) : new T.Color(COLORS.link);
      col.setXYZ(2 * n, c.r, c.g, c.b);
      col.setXYZ(2 * n + 1, c.r, c.g, c.b);
    });
    pos.needsUpdate = col.needsUpdate = true;
    linkLines.geometry.setDrawRange(0, 2 * links.length);
    linkLines.geometry.computeBoundingSphere();
  }
  function segment(color, dashed) {
    const geometry = new T.BufferGeometry();
    geometry.setAttribute("position", new T.BufferAttribute(new Float32Array(6), 3));
    const material = dashed
      ? new T.LineDashedMaterial({ color, dashSize: span * 0.01, gapSize: span * 0.01 })
      : new T.LineBasicMaterial({ color });
    const line = new T.Line(geometry, material);
    world.add(line);
    return line;
  }
  const baseLink = segment(COLORS.link, false);
  const drop = segment(0x707070, true);
  function setSegment(line, a, b) {
    const p = line.geometry.attributes.position;
    p.setXYZ(0, a.x, a.y, a.z);
    p.setXYZ(1, b.x, b.y, b.z);
    p.needsUpdate = true;
    line.geometry.computeBoundingSphere();
    if (line.material.isLineDashedMaterial) line.computeLineDistances();
  }

  // Roadmap guidance: per team, the path planned last and the carrot,
  // when recorded.
  const guidance = run.guidance || null;
  const guides = [];
  if (guidance) {
    const most = Math.max(2, ...guidance.paths.map((p) => p.points.length));
    for (let g = 0; g < guidance.teams; g++) {
      const geometry = new T.BufferGeometry();
      geometry.setAttribute("position", new T.BufferAttribute(new Float32Array(3 * most), 3));
      const line = new T.Line(geometry, new T.LineDashedMaterial({ color: COLORS.guide, dashSize: span * 0.015, gapSize: span * 0.01 }));
      world.add(line);
      const carrot = new T.Mesh(new T.BoxGeometry(body * 2, body * 2, body * 2), new T.MeshBasicMaterial({ color: COLORS.guide }));
      world.add(carrot);
      guides.push({ line, carrot });
    }
    $("guide-note").hidden = false;
  }
  function setGuidance(k, t) {
    if (!guidance) return;
    guides.forEach(({ line, carrot }, g) => {
      let path = null;
      for (const p of guidance.paths) {
        if (p.t > t) break;
        if (p.team === g) path = p;
      }
      line.visible = path !== null;
      if (path) {
        const pos = line.geometry.attributes.position;
        path.points.forEach(([x, y], n) => pos.setXYZ(n, x, y, ground + 2 * lift));
        pos.needsUpdate = true;
        line.geometry.setDrawRange(0, path.points.length);
        line.geometry.computeBoundingSphere();
        line.computeLineDistances();
      }
      const c = guidance.carrots[k][g];
      carrot.visible = c !== null;
      if (c) carrot.position.set(c[0], c[1], ground + body);
    });
  }

  // Three decimals, or four significant digits for huge values.
  const number = (x) => (Math.abs(x) < 1e6 ? x.toFixed(3) : x.toPrecision(4));

  // ---- state at a frame ----
  let current = -1;
  function setFrame(k) {
    k = Math.max(0, Math.min(frameCount - 1, k | 0));
    current = k;
    slider.value = String(k);
    const r = new T.Vector3(f.router[0][k], f.router[1][k], f.router[2][k]);
    router.position.copy(r);
    disk.position.x = diskEdge.position.x = r.x;
    disk.position.y = diskEdge.position.y = r.y;
    setSegment(baseLink, r, baseTop);
    baseLink.visible = !net;
    setSegment(drop, r, new T.Vector3(r.x, r.y, ground));
    if (net) {
      routerParts.forEach((p, n) => {
        const q = f.routers[n];
        p.body.position.set(q[0][k], q[1][k], q[2][k]);
        p.disk.position.x = p.edge.position.x = q[0][k];
        p.disk.position.y = p.edge.position.y = q[1][k];
      });
      setLinks(k);
    }
    const uncovered = [];
    for (let i = 0; i < L; i++) {
      const s = sensors[i], d = f.sensors[i];
      s.group.position.set(d.x[k], d.y[k], ground);
      s.group.rotation.z = d.theta[k];
      const covered = d.covered[k] === 1;
      s.ring.visible = !covered || (net !== null && f.sensor_connected[i][k] !== 1);
      s.linkMaterial.color.setHex(covered ? COLORS.covered : COLORS.uncovered);
      setSegment(s.link, new T.Vector3(d.x[k], d.y[k], ground + body), r);
      if (!covered) uncovered.push(i + 1);
    }
    for (const g of trails) g.setDrawRange(0, k + 1);
    setGuidance(k, f.t[k]);
    const target = f.target[k];
    targetMaterials.forEach((m, j) => {
      const n = j + 1;
      m.color.setHex(target === 0 || n < target ? COLORS.measured : n === target ? COLORS.current : COLORS.pending);
    });
    const t = f.t[k];
    $("time").textContent = `t = ${t.toFixed(2)} s / ${f.t[frameCount - 1].toFixed(2)} s`;
    $("target").textContent = target === 0 ? "all targets measured" : `target ${target} of ${scene.targets.length}`;
    const connected = f.connected[k] === 1;
    const state = $("connected");
    const listed = uncovered.length > 8 ? `${uncovered.slice(0, 8).join(", ")} and ${uncovered.length - 8} more` : uncovered.join(", ");
    state.textContent = connected ? "connected"
      : uncovered.length ? `NOT connected: sensor${uncovered.length > 1 ? "s" : ""} ${listed} not covered` : "NOT connected";
    state.className = connected ? "ok" : "bad";
    $("reward").textContent = `reward \u03d2 = ${number(f.reward[k])}`;
    let last = null;
    for (const e of run.events) {
      if (e.t <= t) last = e;
      else break;
    }
    $("event").textContent = last ? `last event: ${last.text} (t = ${last.t.toFixed(2)} s)` : "no event yet";
    render();
  }

  // ---- camera, rendering, playback ----
  let controls = null;
  if (renderer) {
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    view.appendChild(renderer.domElement);
    controls = new T.OrbitControls(camera, renderer.domElement);
    controls.target.copy(aim);
    controls.update();
    controls.addEventListener("change", render);
    controls.addEventListener("start", () => { framed = false; });
  }
  // Frames the whole workspace box at the view's aspect ratio: along the
  // view direction, the camera backs off until every corner of the box
  // projects inside the view with a 10 % margin (for a corner at offset v
  // from the aim, distance >= v.dir + |v.right| / tan(half width) and
  // >= v.dir + |v.up| / tan(half height)). Until the user moves the camera,
  // every resize frames again; the "f" key frames on demand.
  let framed = true;
  function frameWorkspace() {
    const tanV = 0.9 * Math.tan((camera.fov * Math.PI) / 360);
    const tanH = tanV * camera.aspect;
    const forward = viewDir.clone().negate();
    const right = new T.Vector3().crossVectors(forward, camera.up).normalize();
    const up = new T.Vector3().crossVectors(right, forward);
    let distance = 0;
    for (let k = 0; k < 8; k++) {
      const corner = new T.Vector3(k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]);
      const v = corner.sub(aim);
      const along = v.dot(viewDir);
      distance = Math.max(distance, along + Math.abs(v.dot(right)) / tanH, along + Math.abs(v.dot(up)) / tanV);
    }
    camera.position.copy(aim).addScaledVector(viewDir, distance);
    camera.far = Math.max(span * 50, 4 * distance);
    camera.lookAt(aim);
    camera.updateProjectionMatrix();
    if (controls) {
      controls.target.copy(aim);
      controls.update();
    }
    framed = true;
  }
  function resize() {
    const w = view.clientWidth, h = view.clientHeight;
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    if (framed) frameWorkspace();
    if (renderer) renderer.setSize(w, h);
    render();
  }
  function render() {
    if (renderer) renderer.render(world, camera);
  }
  window.addEventListener("resize", resize);

  let playing = false;
  let simTime = 0;
  let lastWall = null;
  function frameAt(t) {
    let a = 0, b = frameCount - 1;
    if (t >= f.t[b]) return b;
    while (a < b) {
      const m = (a + b + 1) >> 1;
      if (f.t[m] <= t) a = m;
      else b = m - 1;
    }
    return a;
  }
  function tick(now) {
    if (!playing) return;
    if (lastWall !== null) simTime += ((now - lastWall) / 1000) * Number(speedSelect.value);
    lastWall = now;
    if (simTime >= f.t[frameCount - 1]) {
      simTime = f.t[frameCount - 1];
      setPlaying(false);
    }
    const k = frameAt(simTime);
    if (k !== current) setFrame(k);
    if (playing) requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    playing = on;
    playButton.textContent = on ? "\u275a\u275a pause" : "\u25b6 play";
    if (on) {
      if (current >= frameCount - 1) setFrame(0);
      simTime = f.t[current];
      lastWall = null;
      requestAnimationFrame(tick);
    }
  }
  playButton.addEventListener("click", () => setPlaying(!playing));
  slider.addEventListener("input", () => {
    setFrame(Number(slider.value));
    simTime = f.t[current];
  });
  document.addEventListener("keydown", (e) => {
    if (e.target === speedSelect) return;
    if (e.key === " ") {
      e.preventDefault();
      setPlaying(!playing);
    } else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      if (e.target !== slider) setFrame(current + (e.key === "ArrowRight" ? 1 : -1));
    } else if (e.key === "f") {
      frameWorkspace();
      render();
    }
  });

  // Start at #t=SECONDS if given, else at the first frame.
  const start = /(?:^|[#&])t=([0-9.eE+-]+)/.exec(location.hash);
  resize();
  setFrame(start ? frameAt(Number(start[1])) : 0);

  // For scripts and tests: the state, and a way to move the timeline.
  window.skyrelayReplay = {
    frames: frameCount,
    setFrame,
    frame: () => current,
    webgl: renderer !== null,
    // Where the workspace box's corners fall in the view, in normalised
    // device coordinates (-1 to 1 across the view when inside it).
    cornersInView: () => [...Array(8).keys()].map((k) => {
      const c = new T.Vector3(k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]).project(camera);
      return [c.x, c.y];
    }),
  };
  document.body.dataset.ready = "1";
})();
