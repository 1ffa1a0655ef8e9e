// The console: a replay of a run directory (imavm_view) or a live run (imavm_sim --console), the
// same scene and panels either way. window.imavm exposes what the page drew, for the browser tests.

import uPlot from 'uplot';
import { RunLog } from './log';
import { Scene, SceneModel, SceneView } from './scene';

interface Info {
  live: boolean;
  files: string[];
}

/// The leader's P_aug and virtual links of one control tick (imavm_sim's stream).
export interface ScanFrame {
  t: number;
  points: Float32Array; // x, y pairs (world)
  links: Float32Array; // ax, ay, bx, by quadruples (world)
}

function parseScan(text: string): ScanFrame {
  const v = text.split(' ');
  const t = Number(v[1]);
  const n = Number(v[2]);
  const points = new Float32Array(2 * n);
  for (let i = 0; i < 2 * n; ++i) points[i] = Number(v[3 + i]);
  const m = Number(v[3 + 2 * n]);
  const links = new Float32Array(4 * m);
  for (let i = 0; i < 4 * m; ++i) links[i] = Number(v[4 + 2 * n + i]);
  return { t, points, links };
}

type LinkState = 'connecting' | 'live' | 'lost' | 'ended' | 'replay';

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

/// A live feed silent for longer than this reads as a lost link [s] (10 control periods at 20 Hz).
const LOST_AFTER_S = 0.5;

const MODES = ['ASSIST', 'ESCAPE'];

interface PlotSpec {
  title: string;
  series: { col: string; label: string; color: string; norm?: string }[];
}

const PLOTS: PlotSpec[] = [
  {
    title: 'deadlock indices',
    series: [
      { col: 'omega_index', label: 'Ω (entrapment)', color: '#d9480f' },
      { col: 'lambda_stagnation', label: 'λ stagnation', color: '#1971c2' },
      { col: 'lambda_conflict', label: 'λ conflict', color: '#2f9e44' },
      { col: 'D_lock', label: 'D_lock', color: '#212529' },
    ],
  },
  {
    title: 'authority',
    series: [
      { col: 'alpha', label: 'α', color: '#7048e8' },
      { col: 'sigma', label: 'σ', color: '#0c8599' },
      { col: 'mode', label: 'mode (1: escape)', color: '#e67700' },
    ],
  },
  {
    title: 'forces [N]',
    series: [
      { col: 'F_master_x', label: 'F_master long', color: '#c92a2a' },
      { col: 'F_master_y', label: 'F_master lat', color: '#e64980' },
      { col: 'F_avoid_x', label: '|F_avoid|', color: '#495057', norm: 'F_avoid_y' },
      { col: 'F_guide_x', label: '|F_guide|', color: '#2f9e44', norm: 'F_guide_y' },
    ],
  },
  {
    title: 'link and passivity',
    series: [
      { col: 'rtt', label: 'RTT [s]', color: '#1971c2' },
      { col: 'passivity_margin', label: 'passivity margin [J]', color: '#5c940d' },
    ],
  },
];

class Console {
  log: RunLog | null = null;
  view: SceneView;
  live = false;
  link: LinkState = 'connecting';
  row = -1;
  playing = false;
  lastLineAt = 0;
  linesReceived = 0;
  frameTimes: number[] = [];
  mayDrive = false;
  drive: [number, number] = [0, 0];
  ws: WebSocket | null = null;
  plots: { plot: uPlot; spec: PlotSpec }[] = [];
  plotsDirty = true;
  lastPlotUpdate = 0;
  messages: string[] = [];
  private keys = new Set<string>();

  constructor(
    public scene: Scene,
    info: Info,
  ) {
    this.live = info.live;
    this.view = new SceneView($('scene'), scene);
    $('title').textContent = `${scene.name} · ${scene.controller} · ${scene.robots.count} robots`;
    window.addEventListener('resize', () => this.redraw());
  }

  async refreshScene(): Promise<void> {
    this.scene = await (await fetch('api/scene')).json();
    const scan = this.view.scan;
    this.view = new SceneView($('scene'), this.scene);
    this.view.scan = scan;
    $('title').textContent = `${this.scene.name} · ${this.scene.controller} · ${this.scene.robots.count} robots`;
    this.pending = true;
  }

  setLink(s: LinkState, detail = ''): void {
    this.link = s;
    const el = $('link');
    el.className = `link ${s}`;
    el.textContent = `link: ${s}${detail ? ' (' + detail + ')' : ''}`;
  }

  startLog(header: string): void {
    this.log = new RunLog(header);
    this.buildPlots();
  }

  buildPlots(): void {
    const host = $('plots');
    host.innerHTML = '';
    this.plots = [];
    const width = Math.max(300, host.clientWidth - 4);
    for (const spec of PLOTS) {
      const present = spec.series.filter((s) => this.log!.has(s.col));
      if (present.length === 0) continue;
      const sp = { ...spec, series: present };
      const opts: uPlot.Options = {
        title: spec.title,
        width,
        height: 150,
        scales: { x: { time: false } },
        legend: { live: true },
        series: [{ label: 't [s]' }, ...present.map((s) => ({ label: s.label, stroke: s.color, width: 1.25 }))],
        cursor: { drag: { x: false, y: false } },
        hooks: {
          draw: [
            (u: uPlot) => {
              if (!this.log || this.row < 0) return;
              const x = u.valToPos(this.log.t(this.row), 'x', true);
              const ctx = u.ctx;
              ctx.save();
              ctx.strokeStyle = '#c92a2a';
              ctx.lineWidth = 1;
              ctx.beginPath();
              ctx.moveTo(x, u.bbox.top);
              ctx.lineTo(x, u.bbox.top + u.bbox.height);
              ctx.stroke();
              ctx.restore();
            },
          ],
        },
      };
      const div = document.createElement('div');
      host.appendChild(div);
      this.plots.push({ plot: new uPlot(opts, this.plotData(sp), div), spec: sp });
    }
  }

  plotData(spec: PlotSpec): uPlot.AlignedData {
    const log = this.log!;
    const t = log.series('t');
    return [
      t,
      ...spec.series.map((s) => {
        const a = log.series(s.col);
        if (!s.norm) return a;
        const b = log.series(s.norm);
        return a.map((v, i) => Math.hypot(v, b[i]));
      }),
    ] as unknown as uPlot.AlignedData;
  }

  updatePlots(force: boolean): void {
    const now = performance.now();
    if (!force && now - this.lastPlotUpdate < 250) {
      for (const p of this.plots) p.plot.redraw(false, false);
      return;
    }
    this.lastPlotUpdate = now;
    for (const p of this.plots) p.plot.setData(this.plotData(p.spec), true);
  }

  status(): void {
    const log = this.log;
    const k = this.row;
    if (!log || k < 0) return;
    const v = (c: string, d = 3) => {
      const x = log.get(k, c);
      return Number.isFinite(x) ? x.toFixed(d) : '–';
    };
    const mode = MODES[log.get(k, 'mode')] ?? '?';
    const rows: [string, string][] = [
      ['t', `${log.t(k).toFixed(2)} s`],
      ['mode', `<span class="mode-${mode.toLowerCase()}">${mode}</span>`],
      ['α (operator authority)', v('alpha')],
      ['D_lock', v('D_lock')],
      ['Ω · λ_stag · λ_conf', `${v('omega_index')} · ${v('lambda_stagnation')} · ${v('lambda_conflict')}`],
      ['σ (formation scale)', v('sigma')],
      ['intent [m/s]', `${v('intent_long', 2)}, ${v('intent_lat', 2)}`],
      ['command arrived [m/s]', `${v('cmd_long', 2)}, ${v('cmd_lat', 2)}`],
      ['F_master [N]', `${v('F_master_x', 2)}, ${v('F_master_y', 2)}`],
      ['passivity margin [J]', v('passivity_margin')],
      ['RTT', `${(1000 * log.get(k, 'rtt')).toFixed(0)} ms`],
      ['min clearance [m]', v('min_clearance')],
    ];
    if (this.live) rows.push(['page frame rate', `${this.frameRate().toFixed(1)} Hz`]);
    $('status').innerHTML = rows.map(([a, b]) => `<tr><td>${a}</td><td>${b}</td></tr>`).join('');
  }

  /// Rows received per second over the last 2 s.
  frameRate(): number {
    const now = performance.now();
    this.frameTimes = this.frameTimes.filter((x) => now - x < 2000);
    if (this.frameTimes.length < 2) return 0;
    return (1000 * (this.frameTimes.length - 1)) / (this.frameTimes[this.frameTimes.length - 1] - this.frameTimes[0]);
  }

  redraw(): void {
    if (!this.log) return;
    this.view.draw(this.log, this.row, !this.live);
    this.status();
    if (!this.live) {
      const seek = $<HTMLInputElement>('seek');
      if (this.row >= 0) {
        seek.value = String(this.log.t(this.row));
        $('time').textContent = `${this.log.t(this.row).toFixed(2)} s`;
      }
    } else if (this.row >= 0) {
      $('time').textContent = `${this.log.t(this.row).toFixed(2)} s`;
    }
  }

  seek(t: number): void {
    if (!this.log) return;
    this.row = this.log.rowAt(t);
    this.redraw();
    for (const p of this.plots) p.plot.redraw(false, false);
  }

  // ---------------------------------------------------------------- replay
  async replay(): Promise<void> {
    this.setLink('replay');
    const text = await (await fetch('run/signals.csv')).text();
    const lines = text.split('\n');
    this.startLog(lines[0]);
    for (let k = 1; k < lines.length; ++k) if (lines[k]) this.log!.push(lines[k]);
    const log = this.log!;
    const seek = $<HTMLInputElement>('seek');
    seek.min = '0';
    seek.max = String(log.rows.length ? log.t(log.rows.length - 1) : 0);
    seek.addEventListener('input', () => this.seek(Number(seek.value)));
    $('play').addEventListener('click', () => this.togglePlay());
    window.addEventListener('keydown', (e) => {
      if (e.code === 'Space') {
        this.togglePlay();
        e.preventDefault();
      }
    });
    $('drive').style.display = 'none';
    this.updatePlots(true);
    this.seek(0);
  }

  togglePlay(): void {
    if (!this.log || this.log.rows.length === 0) return;
    this.playing = !this.playing;
    $('play').innerHTML = this.playing ? '&#10074;&#10074;' : '&#9654;';
    if (!this.playing) return;
    let last = performance.now();
    const end = this.log.t(this.log.rows.length - 1);
    if (this.row >= this.log.rows.length - 1) this.row = 0;
    let t = this.log.t(Math.max(this.row, 0));
    const tick = (now: number) => {
      if (!this.playing) return;
      const speed = Number($<HTMLSelectElement>('speed').value);
      t = Math.min(end, t + ((now - last) / 1000) * speed);
      last = now;
      this.seek(t);
      if (t >= end) {
        this.togglePlay();
        return;
      }
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  // ---------------------------------------------------------------- live
  connect(): void {
    $('timeline').style.display = 'none';
    const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;
    const ws = new WebSocket(url);
    this.ws = ws;
    ws.onmessage = (ev) => this.onMessage(String(ev.data));
    ws.onclose = () => {
      if (this.link !== 'ended') this.setLink('lost', 'connection closed');
      this.stopDriving();
    };
    setInterval(() => this.watchdog(), 100);
    setInterval(() => this.sendDrive(), 50);
    window.addEventListener('keydown', (e) => this.key(e, true));
    window.addEventListener('keyup', (e) => this.key(e, false));
    window.addEventListener('blur', () => this.keys.clear());
  }

  onMessage(text: string): void {
    if (text.startsWith('{')) {
      const m = JSON.parse(text);
      if (m.type === 'hello') {
        this.mayDrive = !!m.may_drive;
        $('drive-state').textContent = this.mayDrive ? 'driving: keyboard / gamepad' : 'view only';
        this.setLink('live');
        this.lastLineAt = performance.now();
        // from another machine: the token of the page's address (?token=T) asks to drive
        const token = new URLSearchParams(location.search).get('token');
        if (!this.mayDrive && m.takes_token && token) this.ws?.send(JSON.stringify({ type: 'token', token }));
      } else if (m.type === 'token') {
        this.mayDrive = !!m.ok;
        $('drive-state').textContent = this.mayDrive ? 'driving: keyboard / gamepad' : 'view only (token refused)';
      } else if (m.type === 'header') {
        this.startLog(m.columns);
        void this.refreshScene(); // the master learns the robots' geometry with the first state
      } else if (m.type === 'end') {
        this.setLink('ended', m.why);
        this.stopDriving();
      } else if (m.type === 'error') {
        this.messages.push(m.why);
        $('drive-state').textContent = m.why;
      }
      return;
    }
    if (text.startsWith('S ')) {
      this.view.scan = parseScan(text);
      return;
    }
    if (!this.log || !this.log.push(text)) return;
    this.linesReceived++;
    this.lastLineAt = performance.now();
    this.frameTimes.push(this.lastLineAt);
    if (this.link === 'lost') this.setLink('live');
    this.row = this.log.rows.length - 1;
    if (!this.pending) this.pendingSince = this.lastLineAt;
    this.pending = true;
  }

  pending = false;
  /// When the oldest row not yet drawn arrived [ms, performance.now()].
  pendingSince = 0;
  draws = 0;
  /// From a row's arrival to the end of the frame that drew it [ms], the last 2000 frames.
  latencies: number[] = [];

  /// Draws at the display's rate the newest row that arrived (one draw per animation frame at most).
  animate(): void {
    const loop = () => {
      if (this.pending) {
        this.pending = false;
        this.redraw();
        this.updatePlots(false);
        this.draws++;
        this.latencies.push(performance.now() - this.pendingSince);
        if (this.latencies.length > 2000) this.latencies.shift();
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  watchdog(): void {
    if (this.link !== 'live') return;
    const silent = (performance.now() - this.lastLineAt) / 1000;
    if (silent > LOST_AFTER_S) this.setLink('lost', `no data for ${silent.toFixed(1)} s`);
  }

  key(e: KeyboardEvent, down: boolean): void {
    const map: Record<string, string> = {
      ArrowUp: 'f',
      KeyW: 'f',
      ArrowDown: 'b',
      KeyS: 'b',
      ArrowLeft: 'l',
      KeyA: 'l',
      ArrowRight: 'r',
      KeyD: 'r',
    };
    const k = map[e.code];
    if (!k || (e.target as HTMLElement).tagName === 'INPUT') return;
    if (down) this.keys.add(k);
    else this.keys.delete(k);
    e.preventDefault();
  }

  /// Sends the operator's intent at 20 Hz: keys, else the first gamepad's left stick. Rumbles with
  /// |F_master| where the pad has an actuator.
  sendDrive(): void {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN || !this.mayDrive || this.link !== 'live') return;
    const speed = Math.min(2, Math.max(0.1, Number($<HTMLInputElement>('drive-speed').value) || 0.5));
    let vl = (this.keys.has('f') ? 1 : 0) - (this.keys.has('b') ? 1 : 0);
    let vt = (this.keys.has('l') ? 1 : 0) - (this.keys.has('r') ? 1 : 0);
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    const pad = pads && Array.from(pads).find((p) => p);
    if (pad && vl === 0 && vt === 0) {
      const dz = (a: number) => (Math.abs(a) < 0.12 ? 0 : a);
      vl = -dz(pad.axes[1] ?? 0);
      vt = -dz(pad.axes[0] ?? 0);
      const f = this.log && this.row >= 0 ? Math.hypot(this.log.get(this.row, 'F_master_x'), this.log.get(this.row, 'F_master_y')) : 0;
      const act = (pad as unknown as { vibrationActuator?: { playEffect: (t: string, p: object) => Promise<unknown> } })
        .vibrationActuator;
      if (act && f > 0.2) void act.playEffect('dual-rumble', { duration: 60, strongMagnitude: Math.min(1, f / 10), weakMagnitude: 0 });
    }
    const n = Math.hypot(vl, vt);
    if (n > 1) {
      vl /= n;
      vt /= n;
    }
    this.drive = [speed * vl, speed * vt];
    this.ws.send(JSON.stringify({ type: 'drive', v: this.drive }));
  }

  stopDriving(): void {
    this.keys.clear();
    this.drive = [0, 0];
  }
}

declare global {
  interface Window {
    imavm: {
      ready: boolean;
      error: string | null;
      live: () => boolean;
      link: () => LinkState;
      model: () => SceneModel;
      seek: (t: number) => void;
      rows: () => number;
      lines: () => number;
      frameRate: () => number;
      drive: () => [number, number];
      mayDrive: () => boolean;
      messages: () => string[];
      latest: (col: string) => number;
      draws: () => number;
      latencies: () => number[];
      scale: () => number;
      footprint: () => [number, number];
      scanPoints: () => number[];
    };
  }
}

async function main(): Promise<void> {
  window.imavm = {
    ready: false,
    error: null,
    live: () => false,
    link: () => 'connecting',
    model: () => ({ t: 0, row: -1, robots: [], movers: [], scan: null }),
    seek: () => {},
    rows: () => 0,
    lines: () => 0,
    frameRate: () => 0,
    drive: () => [0, 0],
    mayDrive: () => false,
    messages: () => [],
    latest: () => NaN,
    draws: () => 0,
    latencies: () => [],
    scale: () => 0,
    footprint: () => [0, 0],
    scanPoints: () => [],
  };
  try {
    const info: Info = await (await fetch('api/info')).json();
    const scene: Scene = await (await fetch('api/scene')).json();
    const app = new Console(scene, info);
    Object.assign(window.imavm, {
      live: () => app.live,
      link: () => app.link,
      model: () => app.view.model,
      seek: (t: number) => app.seek(t),
      rows: () => app.log?.rows.length ?? 0,
      lines: () => app.linesReceived,
      frameRate: () => app.frameRate(),
      drive: () => app.drive,
      mayDrive: () => app.mayDrive,
      messages: () => app.messages,
      latest: (col: string) => (app.log && app.log.rows.length ? app.log.get(app.log.rows.length - 1, col) : NaN),
      draws: () => app.draws,
      latencies: () => app.latencies.slice(),
      scale: () => app.view.pixelsPerMetre(),
      footprint: () => [scene.robots.length, scene.robots.width],
      scanPoints: () => (app.view.scan ? Array.from(app.view.scan.points) : []),
    });
    if (info.live) {
      app.connect();
      app.animate();
    } else {
      await app.replay();
    }
    window.imavm.ready = true;
  } catch (e) {
    window.imavm.error = String(e);
    $('title').textContent = `error: ${e}`;
  }
}

void main();
