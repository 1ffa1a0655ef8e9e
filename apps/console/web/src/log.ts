// A run's signals.csv, as the replay loads it and the live stream sends it line by line: the
// same columns either way (sim/run_log.cpp declares them).

export class RunLog {
  readonly columns: string[];
  readonly index: Map<string, number>;
  readonly rows: Float64Array[] = [];
  readonly robots: string[];
  readonly movers: number;

  constructor(header: string) {
    this.columns = header.trim().split(',');
    this.index = new Map(this.columns.map((c, i) => [c, i]));
    if (this.columns[0] !== 't') throw new Error(`not a signals.csv header: '${header.slice(0, 40)}'`);
    this.robots = ['leader'];
    for (let i = 1; this.index.has(`f${i}_x`); ++i) this.robots.push(`f${i}`);
    let m = 0;
    while (this.index.has(`mover${m}_x`)) ++m;
    this.movers = m;
  }

  /// Appends one line; returns false for a line that does not have the header's columns.
  push(line: string): boolean {
    const parts = line.split(',');
    if (parts.length !== this.columns.length) return false;
    const row = new Float64Array(parts.length);
    for (let i = 0; i < parts.length; ++i) row[i] = parts[i] === '' ? NaN : Number(parts[i]);
    this.rows.push(row);
    return true;
  }

  static parse(text: string): RunLog {
    const lines = text.split('\n');
    const log = new RunLog(lines[0]);
    for (let k = 1; k < lines.length; ++k) if (lines[k].length > 0) log.push(lines[k]);
    return log;
  }

  has(name: string): boolean {
    return this.index.has(name);
  }

  /// The value of column `name` in row k (NaN when the log has no such column).
  get(k: number, name: string): number {
    const i = this.index.get(name);
    return i === undefined || k < 0 || k >= this.rows.length ? NaN : this.rows[k][i];
  }

  t(k: number): number {
    return this.rows[k][0];
  }

  /// The last row at or before time t (0 before the first).
  rowAt(t: number): number {
    let lo = 0;
    let hi = this.rows.length - 1;
    if (hi < 0) return -1;
    if (t >= this.rows[hi][0]) return hi;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (this.rows[mid][0] <= t + 1e-9) lo = mid;
      else hi = mid - 1;
    }
    return lo;
  }

  /// A column's values for the plots.
  series(name: string): Float64Array {
    const i = this.index.get(name);
    const out = new Float64Array(this.rows.length);
    for (let k = 0; k < this.rows.length; ++k) out[k] = i === undefined ? NaN : this.rows[k][i];
    return out;
  }
}
