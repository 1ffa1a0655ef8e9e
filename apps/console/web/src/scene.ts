// The top-down scene: obstacles and map, the goal, the robots from the URDF footprint (chassis and
// wheels), their trails and the formation's slots, the moving obstacles, the leader's LiDAR range
// and the arrows of the operator's intent, the command that arrived, v_L and F_master.

import { RunLog } from './log';

export interface Shape {
  type: 'box' | 'cylinder';
  x?: number;
  y?: number;
  w?: number;
  h?: number;
  yaw?: number;
  r?: number;
  map?: boolean;
}

export interface Scene {
  name: string;
  controller: string;
  duration: number;
  robots: { count: number; length: number; width: number; wheel_radius: number; wheels: number[][]; lidar_range: number };
  start: number[];
  offsets: number[][];
  goal: { x: number; y: number; radius: number } | null;
  obstacles: Shape[];
  movers: (Shape | null)[];
}

export interface DrawnRobot {
  name: string;
  x: number;
  y: number;
  theta: number;
  px: number; // where its centre was drawn on the canvas [CSS px]
  py: number;
  color: string;
}

/// What the last frame drew: read back by the browser tests.
export interface SceneModel {
  t: number;
  row: number;
  robots: DrawnRobot[];
  movers: { x: number; y: number }[];
  scan: { t: number; points: number; links: number } | null;
}

export interface ScanView {
  t: number;
  points: Float32Array;
  links: Float32Array;
}

export const ROBOT_COLORS = ['#d9480f', '#1971c2', '#2f9e44', '#7048e8', '#c2255c', '#0c8599', '#5c940d', '#e67700'];

export class SceneView {
  private ctx: CanvasRenderingContext2D;
  private scale = 1;
  private ox = 0;
  private oy = 0;
  model: SceneModel = { t: 0, row: -1, robots: [], movers: [], scan: null };
  /// The leader's latest P_aug and virtual links (live from imavm_sim only: not in the log).
  scan: ScanView | null = null;

  constructor(
    private canvas: HTMLCanvasElement,
    private scene: Scene,
  ) {
    const ctx = canvas.getContext('2d', { willReadFrequently: true });
    if (!ctx) throw new Error('no 2-D canvas');
    this.ctx = ctx;
  }

  /// The world box to frame: the obstacles, the start, the goal and (when given) the path so far.
  private extent(log: RunLog | null): [number, number, number, number] {
    let x0 = Infinity;
    let y0 = Infinity;
    let x1 = -Infinity;
    let y1 = -Infinity;
    const add = (x: number, y: number, m = 0) => {
      if (!Number.isFinite(x) || !Number.isFinite(y)) return;
      x0 = Math.min(x0, x - m);
      y0 = Math.min(y0, y - m);
      x1 = Math.max(x1, x + m);
      y1 = Math.max(y1, y + m);
    };
    const s = this.scene;
    add(s.start[0], s.start[1], 1.5);
    if (s.goal) add(s.goal.x, s.goal.y, s.goal.radius + 0.5);
    for (const o of s.obstacles) {
      const r = o.type === 'cylinder' ? o.r! : 0.5 * Math.hypot(o.w!, o.h!);
      add(o.x!, o.y!, r);
    }
    if (log && log.rows.length > 0) {
      const step = Math.max(1, Math.floor(log.rows.length / 400));
      for (let k = 0; k < log.rows.length; k += step)
        for (const r of log.robots) add(log.get(k, `${r}_x`), log.get(k, `${r}_y`), 0.6);
    }
    return [x0, y0, x1, y1];
  }

  private fit(log: RunLog | null): void {
    const dpr = window.devicePixelRatio || 1;
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    if (this.canvas.width !== Math.round(w * dpr) || this.canvas.height !== Math.round(h * dpr)) {
      this.canvas.width = Math.round(w * dpr);
      this.canvas.height = Math.round(h * dpr);
    }
    const [x0, y0, x1, y1] = this.extent(log);
    const pad = 12;
    this.scale = Math.min((w - 2 * pad) / Math.max(x1 - x0, 1e-3), (h - 2 * pad) / Math.max(y1 - y0, 1e-3));
    this.ox = pad + 0.5 * (w - 2 * pad - this.scale * (x1 - x0)) - this.scale * x0;
    this.oy = pad + 0.5 * (h - 2 * pad - this.scale * (y1 - y0)) + this.scale * y1;
    this.ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  }

  pixelsPerMetre(): number {
    return this.scale;
  }

  /// World [m] to canvas [CSS px] (y up).
  px(x: number, y: number): [number, number] {
    return [this.ox + this.scale * x, this.oy - this.scale * y];
  }

  draw(log: RunLog, k: number, frameAll: boolean): void {
    const c = this.ctx;
    this.fit(frameAll ? log : null);
    c.clearRect(0, 0, this.canvas.width, this.canvas.height);
    this.grid();
    this.obstacles();
    if (this.scene.goal) {
      const g = this.scene.goal;
      const [gx, gy] = this.px(g.x, g.y);
      c.beginPath();
      c.arc(gx, gy, g.radius * this.scale, 0, 2 * Math.PI);
      c.fillStyle = 'rgba(47,158,68,0.15)';
      c.fill();
      c.strokeStyle = '#2f9e44';
      c.setLineDash([4, 3]);
      c.stroke();
      c.setLineDash([]);
    }
    const model: SceneModel = { t: k >= 0 ? log.t(k) : 0, row: k, robots: [], movers: [], scan: null };
    if (k < 0) {
      this.model = model;
      return;
    }
    this.trails(log, k);
    this.slots(log, k);
    this.lidar(log, k);
    if (this.scan && Math.abs(this.scan.t - log.t(k)) < 0.5) {
      this.drawScan(this.scan);
      model.scan = { t: this.scan.t, points: this.scan.points.length / 2, links: this.scan.links.length / 4 };
    }
    for (let m = 0; m < log.movers; ++m) {
      const x = log.get(k, `mover${m}_x`);
      const y = log.get(k, `mover${m}_y`);
      model.movers.push({ x, y });
      this.mover(this.scene.movers[m] ?? { type: 'cylinder', r: 0.25 }, x, y);
    }
    this.arrows(log, k); // under the robots: each arrow leaves the leader's chassis
    log.robots.forEach((r, i) => {
      const x = log.get(k, `${r}_x`);
      const y = log.get(k, `${r}_y`);
      const theta = log.get(k, `${r}_theta`);
      const color = ROBOT_COLORS[i % ROBOT_COLORS.length];
      this.robot(x, y, theta, color);
      const [px, py] = this.px(x, y);
      model.robots.push({ name: r, x, y, theta, px, py, color });
    });
    this.model = model;
  }

  private grid(): void {
    const c = this.ctx;
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    const step = this.scale > 40 ? 1 : this.scale > 8 ? 5 : 10;
    c.strokeStyle = '#eef0f2';
    c.lineWidth = 1;
    const x0 = Math.floor(-this.ox / this.scale / step) * step;
    const x1 = (w - this.ox) / this.scale;
    for (let x = x0; x <= x1; x += step) {
      const [px] = this.px(x, 0);
      c.beginPath();
      c.moveTo(px, 0);
      c.lineTo(px, h);
      c.stroke();
    }
    const y0 = Math.floor((this.oy - h) / this.scale / step) * step;
    const y1 = this.oy / this.scale;
    for (let y = y0; y <= y1; y += step) {
      const [, py] = this.px(0, y);
      c.beginPath();
      c.moveTo(0, py);
      c.lineTo(w, py);
      c.stroke();
    }
  }

  private shapePath(o: Shape, x: number, y: number): void {
    const c = this.ctx;
    c.beginPath();
    if (o.type === 'cylinder') {
      const [px, py] = this.px(x, y);
      c.arc(px, py, o.r! * this.scale, 0, 2 * Math.PI);
      return;
    }
    const cy = Math.cos(o.yaw ?? 0);
    const sy = Math.sin(o.yaw ?? 0);
    const hw = 0.5 * o.w!;
    const hh = 0.5 * o.h!;
    const corners = [
      [hw, hh],
      [-hw, hh],
      [-hw, -hh],
      [hw, -hh],
    ].map(([a, b]) => this.px(x + cy * a - sy * b, y + sy * a + cy * b));
    c.moveTo(corners[0][0], corners[0][1]);
    for (const p of corners.slice(1)) c.lineTo(p[0], p[1]);
    c.closePath();
  }

  private obstacles(): void {
    const c = this.ctx;
    for (const o of this.scene.obstacles) {
      this.shapePath(o, o.x!, o.y!);
      c.fillStyle = o.map ? '#495057' : '#adb5bd';
      c.fill();
      c.strokeStyle = '#343a40';
      c.lineWidth = 1;
      c.stroke();
    }
  }

  private mover(o: Shape, x: number, y: number): void {
    this.shapePath(o, x, y);
    this.ctx.fillStyle = '#f59f00';
    this.ctx.fill();
    this.ctx.strokeStyle = '#7c4a03';
    this.ctx.stroke();
  }

  private trails(log: RunLog, k: number): void {
    const c = this.ctx;
    const step = Math.max(1, Math.floor(k / 2000));
    log.robots.forEach((r, i) => {
      c.beginPath();
      for (let j = 0; j <= k; j += step) {
        const [px, py] = this.px(log.get(j, `${r}_x`), log.get(j, `${r}_y`));
        if (j === 0) c.moveTo(px, py);
        else c.lineTo(px, py);
      }
      c.strokeStyle = ROBOT_COLORS[i % ROBOT_COLORS.length] + '88';
      c.lineWidth = 1.5;
      c.stroke();
    });
  }

  /// The formation's nominal slots about the leader (Eq. (16)'s offsets, before compression).
  private slots(log: RunLog, k: number): void {
    const c = this.ctx;
    const x = log.get(k, 'leader_x');
    const y = log.get(k, 'leader_y');
    const th = log.get(k, 'leader_theta');
    const ct = Math.cos(th);
    const st = Math.sin(th);
    c.strokeStyle = '#868e96';
    c.lineWidth = 1;
    for (const [a, b] of this.scene.offsets) {
      const [px, py] = this.px(x + ct * a - st * b, y + st * a + ct * b);
      c.beginPath();
      c.moveTo(px - 4, py - 4);
      c.lineTo(px + 4, py + 4);
      c.moveTo(px - 4, py + 4);
      c.lineTo(px + 4, py - 4);
      c.stroke();
    }
  }

  private lidar(log: RunLog, k: number): void {
    const c = this.ctx;
    const [px, py] = this.px(log.get(k, 'leader_x'), log.get(k, 'leader_y'));
    c.beginPath();
    c.arc(px, py, this.scene.robots.lidar_range * this.scale, 0, 2 * Math.PI);
    c.strokeStyle = 'rgba(217,72,15,0.25)';
    c.setLineDash([2, 4]);
    c.stroke();
    c.setLineDash([]);
  }

  /// P_aug as dots (returns and Eq. (14)'s virtual points), the virtual links as dashed segments.
  private drawScan(s: ScanView): void {
    const c = this.ctx;
    c.fillStyle = '#e03131';
    for (let i = 0; i < s.points.length; i += 2) {
      const [px, py] = this.px(s.points[i], s.points[i + 1]);
      c.fillRect(px - 1.5, py - 1.5, 3, 3);
    }
    c.strokeStyle = '#9c36b5';
    c.lineWidth = 1.5;
    c.setLineDash([4, 3]);
    c.beginPath();
    for (let i = 0; i < s.links.length; i += 4) {
      const [ax, ay] = this.px(s.links[i], s.links[i + 1]);
      const [bx, by] = this.px(s.links[i + 2], s.links[i + 3]);
      c.moveTo(ax, ay);
      c.lineTo(bx, by);
    }
    c.stroke();
    c.setLineDash([]);
  }

  private robot(x: number, y: number, theta: number, color: string): void {
    const c = this.ctx;
    const R = this.scene.robots;
    const [px, py] = this.px(x, y);
    c.save();
    c.translate(px, py);
    c.rotate(-theta);
    const s = this.scale;
    c.fillStyle = color;
    c.strokeStyle = '#212529';
    c.lineWidth = 1;
    c.fillRect((-R.length / 2) * s, (-R.width / 2) * s, R.length * s, R.width * s);
    c.strokeRect((-R.length / 2) * s, (-R.width / 2) * s, R.length * s, R.width * s);
    // the four Mecanum wheels (Eq. (4)'s l_x, l_y and r), over the chassis' corners
    c.fillStyle = '#212529';
    for (const [wx, wy] of R.wheels) {
      const wl = 2 * R.wheel_radius * s;
      const ww = Math.max(0.05 * s, 2);
      c.fillRect(wx * s - wl / 2, -wy * s - ww / 2, wl, ww);
    }
    // heading
    c.beginPath();
    c.moveTo(0, 0);
    c.lineTo((R.length / 2) * s, 0);
    c.strokeStyle = '#fff';
    c.lineWidth = 2;
    c.stroke();
    c.restore();
  }

  private arrow(x: number, y: number, dx: number, dy: number, color: string, perUnit: number): void {
    if (!Number.isFinite(dx) || !Number.isFinite(dy) || Math.hypot(dx, dy) < 1e-6) return;
    const c = this.ctx;
    const [ax, ay] = this.px(x, y);
    const bx = ax + dx * perUnit * this.scale;
    const by = ay - dy * perUnit * this.scale;
    const ang = Math.atan2(by - ay, bx - ax);
    c.strokeStyle = color;
    c.fillStyle = color;
    c.lineWidth = 2;
    c.beginPath();
    c.moveTo(ax, ay);
    c.lineTo(bx, by);
    c.stroke();
    c.beginPath();
    c.moveTo(bx, by);
    c.lineTo(bx - 8 * Math.cos(ang - 0.4), by - 8 * Math.sin(ang - 0.4));
    c.lineTo(bx - 8 * Math.cos(ang + 0.4), by - 8 * Math.sin(ang + 0.4));
    c.closePath();
    c.fill();
  }

  /// The operator's intent and the command that arrived (body frame, rotated into the world), v_L
  /// (world) and F_master (the device's frame is the leader's body frame).
  private arrows(log: RunLog, k: number): void {
    const x = log.get(k, 'leader_x');
    const y = log.get(k, 'leader_y');
    const th = log.get(k, 'leader_theta');
    const ct = Math.cos(th);
    const st = Math.sin(th);
    const body = (a: number, b: number): [number, number] => [ct * a - st * b, st * a + ct * b];
    const [ix, iy] = body(log.get(k, 'intent_long'), log.get(k, 'intent_lat'));
    this.arrow(x, y, ix, iy, '#868e96', 2);
    const [cx, cy] = body(log.get(k, 'cmd_long'), log.get(k, 'cmd_lat'));
    this.arrow(x, y, cx, cy, '#1971c2', 2);
    this.arrow(x, y, log.get(k, 'vL_x'), log.get(k, 'vL_y'), '#2f9e44', 2);
    const [fx, fy] = body(log.get(k, 'F_master_x'), log.get(k, 'F_master_y'));
    this.arrow(x, y, fx, fy, '#c92a2a', 0.1);
  }
}
