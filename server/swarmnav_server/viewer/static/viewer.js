// swarmnav viewer: draws one world of a live session from the server's event stream.
// Plain script, no build step. window.swarmnavViewer exposes counters for tests.
'use strict';

(() => {
  const ACTION_COLOURS = ['#1f77b4', '#8c8c8c', '#2ca02c', '#ff7f0e', '#9467bd', '#d62728'];
  // An agent with no action yet (the frame of a reset, or the one copied when a viewer
  // connects) is drawn hollow: no fill colour that could be read as an action it took.
  const NO_ACTION_FILL = '#ffffff';
  const $ = (id) => document.getElementById(id);
  const canvas = $('arena');
  const ctx = canvas.getContext('2d');
  const debug = {
    agentsDrawn: 0, framesDrawn: 0, framesReceived: 0, scenes: 0, lastStep: -1, selected: -1,
    raysDrawn: 0, trianglesDrawn: 0, pathsDrawn: 0, connects: 0, session: '', world: 0,
    hollowDrawn: 0, firstFrameNoAction: -1,
  };
  window.swarmnavViewer = debug;
  // Where agent ``a`` of the current frame is on screen (client coordinates), for tests.
  debug.agentOnScreen = (a) => {
    if (!state.scene || !state.frame || a < 0 || a >= state.frame.n) return null;
    const v = view();
    const rect = canvas.getBoundingClientRect();
    return [
      rect.left + (v.x(state.frame.pos[2 * a]) * rect.width) / canvas.width,
      rect.top + (v.y(state.frame.pos[2 * a + 1]) * rect.height) / canvas.height,
    ];
  };

  const state = {
    sessions: [], session: '', world: 0, agent: -1, source: null,
    scene: null, frame: null, history: [], pending: false, firstWorld: 0,
  };

  // ---------------------------------------------------------------- decoding

  function bytes(b64) {
    const text = atob(b64);
    const out = new Uint8Array(text.length);
    for (let i = 0; i < text.length; i++) out[i] = text.charCodeAt(i);
    return out;
  }
  const f32 = (b64) => new Float32Array(bytes(b64).buffer);
  const i32 = (b64) => new Int32Array(bytes(b64).buffer);
  const i8 = (b64) => new Int8Array(bytes(b64).buffer);

  function decodeScene(s) {
    s.triangles = f32(s.triangles);
    return s;
  }

  function decodeFrame(f) {
    f.pos = f32(f.pos); f.head = f32(f.head); f.goal = f32(f.goal); f.act = i8(f.act);
    f.pathPts = f32(f.pathPts); f.pathOff = i32(f.pathOff);
    return f;
  }

  // ---------------------------------------------------------------- drawing

  function view() {
    const h = state.scene.halfSize;
    const size = canvas.width;
    const margin = 10;
    const scale = (size - 2 * margin) / (2 * h);
    return {
      scale,
      x: (x) => margin + (x + h) * scale,
      y: (y) => margin + (h - y) * scale,
      toWorld: (px, py) => [(px - margin) / scale - h, h - (py - margin) / scale],
    };
  }

  function layer(name) { return $('layer-' + name).checked; }

  function draw() {
    state.pending = false;
    const scene = state.scene;
    const frame = state.frame;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (!scene) return;
    const v = view();
    const h = scene.halfSize;
    ctx.fillStyle = '#fafafa';
    ctx.fillRect(v.x(-h), v.y(h), 2 * h * v.scale, 2 * h * v.scale);
    debug.trianglesDrawn = 0;
    if (layer('navmesh')) {
      const t = scene.triangles;
      ctx.strokeStyle = 'rgba(0, 150, 136, 0.35)';
      ctx.lineWidth = 0.5;
      ctx.beginPath();
      for (let i = 0; i < t.length; i += 6) {
        ctx.moveTo(v.x(t[i]), v.y(t[i + 1]));
        ctx.lineTo(v.x(t[i + 2]), v.y(t[i + 3]));
        ctx.lineTo(v.x(t[i + 4]), v.y(t[i + 5]));
        ctx.closePath();
      }
      ctx.stroke();
      debug.trianglesDrawn = t.length / 6;
    }
    ctx.fillStyle = '#9e9e9e';
    ctx.strokeStyle = '#616161';
    ctx.lineWidth = 1;
    for (const poly of scene.obstacles) {
      ctx.beginPath();
      for (let i = 0; i < poly.length; i += 2) {
        if (i === 0) ctx.moveTo(v.x(poly[i]), v.y(poly[i + 1]));
        else ctx.lineTo(v.x(poly[i]), v.y(poly[i + 1]));
      }
      ctx.closePath();
      ctx.fill();
      ctx.stroke();
    }
    ctx.strokeStyle = '#212121';
    ctx.lineWidth = 2;
    ctx.strokeRect(v.x(-h), v.y(h), 2 * h * v.scale, 2 * h * v.scale);
    if (!frame || frame.epoch !== scene.epoch) return;
    const n = frame.n;
    const colour = (a) => (frame.act[a] >= 0 ? ACTION_COLOURS[frame.act[a]] : NO_ACTION_FILL);
    let hollow = 0;
    debug.pathsDrawn = 0;
    if (layer('paths')) {
      ctx.lineWidth = 0.8;
      for (let a = 0; a < n; a++) {
        const start = frame.pathOff[a];
        const end = frame.pathOff[a + 1];
        if (end <= start) continue;
        ctx.strokeStyle = a === state.agent ? '#000000' : 'rgba(33, 33, 33, 0.2)';
        ctx.beginPath();
        ctx.moveTo(v.x(frame.pos[2 * a]), v.y(frame.pos[2 * a + 1]));
        for (let k = start; k < end; k++) ctx.lineTo(v.x(frame.pathPts[2 * k]), v.y(frame.pathPts[2 * k + 1]));
        ctx.stroke();
        ctx.fillStyle = a === state.agent ? '#000000' : 'rgba(33, 33, 33, 0.35)';
        for (let k = start; k < end - 1; k++) {
          ctx.fillRect(v.x(frame.pathPts[2 * k]) - 1.5, v.y(frame.pathPts[2 * k + 1]) - 1.5, 3, 3);
        }
        debug.pathsDrawn++;
      }
    }
    if (layer('goals')) {
      const g = Math.max(scene.arrival * v.scale, 2.5);
      ctx.lineWidth = 1.2;
      for (let a = 0; a < n; a++) {
        const gx = v.x(frame.goal[2 * a]);
        const gy = v.y(frame.goal[2 * a + 1]);
        ctx.strokeStyle = a === state.agent ? '#000000' : 'rgba(198, 40, 40, 0.55)';
        ctx.beginPath();
        ctx.moveTo(gx - g, gy - g); ctx.lineTo(gx + g, gy + g);
        ctx.moveTo(gx - g, gy + g); ctx.lineTo(gx + g, gy - g);
        ctx.stroke();
      }
    }
    debug.raysDrawn = 0;
    const rays = frame.rays;
    if (rays && rays.agent === state.agent && state.agent >= 0 && state.agent < n) {
      const ax = frame.pos[2 * state.agent];
      const ay = frame.pos[2 * state.agent + 1];
      const heading = frame.head[state.agent];
      const count = rays.dist.length;
      ctx.lineWidth = 1;
      for (let j = 0; j < count; j++) {
        const angle = heading + (2 * Math.PI * j) / count;
        const d = rays.dist[j];
        const hit = d < scene.rayRange - 1e-3;
        ctx.strokeStyle = rays.agentHit[j] ? 'rgba(229, 57, 53, 0.95)' : hit ? 'rgba(66, 66, 66, 0.85)' : 'rgba(255, 179, 0, 0.55)';
        ctx.beginPath();
        ctx.moveTo(v.x(ax), v.y(ay));
        ctx.lineTo(v.x(ax + d * Math.cos(angle)), v.y(ay + d * Math.sin(angle)));
        ctx.stroke();
        debug.raysDrawn++;
      }
    }
    const r = Math.max(scene.radius * v.scale, 2.5);
    for (let a = 0; a < n; a++) {
      const x = v.x(frame.pos[2 * a]);
      const y = v.y(frame.pos[2 * a + 1]);
      ctx.fillStyle = colour(a);
      ctx.beginPath();
      ctx.arc(x, y, r, 0, 2 * Math.PI);
      ctx.fill();
      if (frame.act[a] < 0) {
        ctx.strokeStyle = '#424242';
        ctx.lineWidth = 1;
        ctx.stroke();
        hollow++;
      }
      const hd = frame.head[a];
      ctx.strokeStyle = '#000000';
      ctx.lineWidth = 1;
      ctx.beginPath();
      ctx.moveTo(x, y);
      ctx.lineTo(x + 1.8 * r * Math.cos(hd), y - 1.8 * r * Math.sin(hd));
      ctx.stroke();
      if (a === state.agent) {
        ctx.lineWidth = 2;
        ctx.beginPath();
        ctx.arc(x, y, r + 3, 0, 2 * Math.PI);
        ctx.stroke();
      }
    }
    debug.agentsDrawn = n;
    debug.hollowDrawn = hollow;
    debug.framesDrawn++;
    debug.lastStep = frame.step;
    canvas.dataset.agentsDrawn = String(n);
  }

  function schedule() {
    if (!state.pending) {
      state.pending = true;
      requestAnimationFrame(draw);
    }
  }

  // ---------------------------------------------------------------- panel

  const fmt = (x, digits = 3) => (x === null || x === undefined ? '–' : Number(x).toFixed(digits));
  const pair = (a, b, digits) => `${fmt(a, digits)} / ${fmt(b, digits)}`;

  function panel(frame) {
    const now = frame.t;
    const hist = state.history;
    if (hist.length && (frame.step < hist[hist.length - 1][1] || frame.epoch !== hist[hist.length - 1][2])) hist.length = 0;
    hist.push([now, frame.step, frame.epoch]);
    while (hist.length > 2 && now - hist[0][0] > 2.0) hist.shift();
    const span = hist.length > 1 ? hist[hist.length - 1][0] - hist[0][0] : 0;
    const rate = span > 0 ? (hist[hist.length - 1][1] - hist[0][1]) / span : null;
    $('s-step').textContent = String(frame.step);
    $('s-rate').textContent = rate === null ? '–' : rate.toFixed(0);
    $('s-agents').textContent = String(frame.n);
    $('s-since').textContent = `step ${frame.since}`;
    $('s-trials').textContent = `${frame.tally.trials} / ${frame.total.trials}`;
    $('s-success').textContent = pair(frame.tally.success_rate, frame.total.success_rate);
    $('s-collision').textContent = pair(frame.tally.collision_rate, frame.total.collision_rate);
    $('s-edp').textContent = pair(frame.tally.edp_mean, frame.total.edp_mean);
    $('s-dropped').textContent = String(frame.dropped);
    $('s-selected').textContent = state.agent >= 0 ? `agent ${state.agent} (id ${state.world * frame.n + state.agent})` : '– (click one)';
  }

  function legend(names) {
    const list = $('legend');
    list.textContent = '';
    names.forEach((name, i) => {
      const item = document.createElement('li');
      const swatch = document.createElement('span');
      swatch.className = 'swatch';
      swatch.style.background = ACTION_COLOURS[i];
      item.append(swatch, `a${i} ${name}`);
      list.append(item);
    });
    const item = document.createElement('li');
    const swatch = document.createElement('span');
    swatch.className = 'swatch';
    swatch.style.background = NO_ACTION_FILL;
    swatch.style.border = '1px solid #424242';
    item.append(swatch, 'no action yet');
    list.append(item);
  }

  const sessionLabel = (s) => `${s.scenario} · ${s.worlds}×${s.agents} · step ${s.step} · ${s.id.slice(0, 6)}`;

  // The picker's entry of the watched session follows the frames' step number.
  function pickerStep(step) {
    const current = state.sessions.find((s) => s.id === state.session);
    if (!current || current.step === step) return;
    current.step = step;
    const option = Array.from($('session').options).find((o) => o.value === current.id);
    if (option) option.textContent = sessionLabel(current);
  }

  function status(text) { $('status').textContent = text; }

  // ---------------------------------------------------------------- data

  async function loadSessions() {
    let reply;
    try {
      reply = await fetch('/api/sessions', { credentials: 'same-origin', cache: 'no-store' });
    } catch (err) {
      status(`cannot reach the server (${err})`);
      return;
    }
    if (reply.status === 401) {
      $('login').hidden = false;
      status('log in with the server\'s token');
      return;
    }
    $('login').hidden = true;
    const body = await reply.json();
    state.sessions = body.sessions;
    const select = $('session');
    select.textContent = '';
    if (!state.sessions.length) {
      const none = document.createElement('option');
      none.value = '';
      none.textContent = '(no live session)';
      select.append(none);
    }
    for (const s of state.sessions) {
      const option = document.createElement('option');
      option.value = s.id;
      option.textContent = sessionLabel(s);
      select.append(option);
    }
    const known = state.sessions.some((s) => s.id === state.session);
    if (!known) {
      state.session = state.sessions.length ? state.sessions[0].id : '';
      state.world = state.sessions.length ? Math.min(state.firstWorld, state.sessions[0].worlds - 1) : 0;
      state.firstWorld = 0;
      state.agent = -1;
      connect();
    }
    select.value = state.session;
    const current = state.sessions.find((s) => s.id === state.session);
    $('world').max = current ? String(current.worlds - 1) : '0';
    if (!state.session) status('no live session: Reset one over gRPC, then reload');
  }

  function connect() {
    if (state.source) state.source.close();
    state.source = null;
    state.frame = null;
    state.history = [];
    debug.session = state.session;
    debug.world = state.world;
    debug.selected = state.agent;
    $('world').value = String(state.world);
    if (!state.session) { schedule(); return; }
    const query = new URLSearchParams({ session: state.session, world: state.world, agent: state.agent, fps: 20 });
    const source = new EventSource(`/api/stream?${query}`);
    state.source = source;
    debug.connects++;
    status('connecting…');
    source.addEventListener('scene', (event) => {
      state.scene = decodeScene(JSON.parse(event.data));
      debug.scenes++;
      $('s-scenario').textContent = `${state.scene.scenario} (world ${state.scene.world} of ${state.scene.worlds})`;
      legend(state.scene.actions);
      schedule();
    });
    source.addEventListener('frame', (event) => {
      const frame = decodeFrame(JSON.parse(event.data));
      if (debug.firstFrameNoAction < 0) debug.firstFrameNoAction = frame.act.filter((x) => x < 0).length;
      debug.framesReceived++;
      state.frame = frame;
      panel(frame);
      pickerStep(frame.step);
      status('live');
      schedule();
    });
    source.addEventListener('gone', () => {
      source.close();
      status('the session was closed or expired');
      setTimeout(loadSessions, 1000);
    });
    source.onerror = () => {
      if (source.readyState === EventSource.CLOSED) {
        status('stream refused; reloading the session list');
        setTimeout(loadSessions, 2000);
      } else {
        status('reconnecting…');
      }
    };
  }

  // ---------------------------------------------------------------- input

  canvas.addEventListener('click', (event) => {
    if (!state.scene || !state.frame) return;
    const rect = canvas.getBoundingClientRect();
    const px = ((event.clientX - rect.left) * canvas.width) / rect.width;
    const py = ((event.clientY - rect.top) * canvas.height) / rect.height;
    const v = view();
    const [wx, wy] = v.toWorld(px, py);
    const f = state.frame;
    let best = -1;
    let bestD = Math.max(3 * state.scene.radius, 8 / v.scale) ** 2;
    for (let a = 0; a < f.n; a++) {
      const d = (f.pos[2 * a] - wx) ** 2 + (f.pos[2 * a + 1] - wy) ** 2;
      if (d < bestD) { bestD = d; best = a; }
    }
    if (best !== state.agent) {
      state.agent = best;
      connect();
    }
  });

  $('session').addEventListener('change', (event) => {
    state.session = event.target.value;
    state.world = 0;
    state.agent = -1;
    const current = state.sessions.find((s) => s.id === state.session);
    $('world').max = current ? String(current.worlds - 1) : '0';
    connect();
  });

  $('world').addEventListener('change', (event) => {
    const current = state.sessions.find((s) => s.id === state.session);
    const max = current ? current.worlds - 1 : 0;
    const w = Math.min(Math.max(parseInt(event.target.value, 10) || 0, 0), max);
    state.world = w;
    state.agent = -1;
    connect();
  });

  for (const name of ['navmesh', 'paths', 'goals']) $('layer-' + name).addEventListener('change', schedule);
  $('refresh').addEventListener('click', loadSessions);

  $('login').addEventListener('submit', async (event) => {
    event.preventDefault();
    const reply = await fetch('/api/login', {
      method: 'POST', credentials: 'same-origin',
      headers: { 'Content-Type': 'application/x-www-form-urlencoded' },
      body: new URLSearchParams({ token: $('token').value }),
    });
    $('token').value = '';
    if (reply.ok) {
      $('login-error').textContent = '';
      loadSessions();
    } else {
      $('login-error').textContent = 'the token is not accepted by this server';
    }
  });

  const params = new URLSearchParams(location.search);
  state.firstWorld = Math.max(parseInt(params.get('world'), 10) || 0, 0);
  loadSessions();
  setInterval(() => { if ($('login').hidden) loadSessions(); }, 5000);
  draw();
})();
