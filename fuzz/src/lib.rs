//! Turning fuzzer bytes into the numbers the targets feed to artreg-core.
//!
//! Every reader is total: past the end of the input it yields zeros, so any byte string is a
//! valid input. Values come in two kinds: *raw* f64 (any bit pattern: NaN, inf, subnormals,
//! 1e308) to look for panics, and *moderate* values (a 16-bit integer scaled into a range) on
//! which the targets also check mathematical invariants.

/// A cursor over the fuzzer's bytes.
pub struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    /// Reads from `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// Whether every byte has been read.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The next byte (0 past the end).
    pub fn u8(&mut self) -> u8 {
        match self.data.split_first() {
            Some((&b, rest)) => {
                self.data = rest;
                b
            }
            None => 0,
        }
    }

    /// The next 8 bytes as an f64 (little endian, zero-padded): any bit pattern.
    pub fn raw(&mut self) -> f64 {
        let mut b = [0u8; 8];
        for x in b.iter_mut() {
            *x = self.u8();
        }
        f64::from_le_bytes(b)
    }

    /// The next 2 bytes as a value in `[-scale, scale]`.
    pub fn moderate(&mut self, scale: f64) -> f64 {
        let v = i16::from_le_bytes([self.u8(), self.u8()]);
        f64::from(v) / 32768.0 * scale
    }

    /// A raw value when `raw`, else a moderate one.
    pub fn value(&mut self, raw: bool, scale: f64) -> f64 {
        if raw {
            self.raw()
        } else {
            self.moderate(scale)
        }
    }

    /// `N` values, as [`Bytes::value`].
    pub fn array<const N: usize>(&mut self, raw: bool, scale: f64) -> [f64; N] {
        let mut out = [0.0; N];
        for x in out.iter_mut() {
            *x = self.value(raw, scale);
        }
        out
    }

    /// A small positive value in `[lo, hi]` (moderate) or any raw f64.
    pub fn positive(&mut self, raw: bool, lo: f64, hi: f64) -> f64 {
        if raw {
            self.raw()
        } else {
            lo + (hi - lo) * (f64::from(u16::from_le_bytes([self.u8(), self.u8()])) / 65535.0)
        }
    }

    /// Up to `max` points with coordinates as [`Bytes::value`]; a point may repeat an earlier
    /// one exactly (duplicates and exact ties are what break nearest-neighbour code).
    pub fn points(&mut self, max: usize, raw: bool, scale: f64) -> Vec<[f64; 3]> {
        let n = usize::from(self.u8()) % (max + 1);
        let mut out: Vec<[f64; 3]> = Vec::with_capacity(n);
        for _ in 0..n {
            let tag = self.u8();
            if tag >= 224 && !out.is_empty() {
                let k = usize::from(tag) % out.len();
                out.push(out[k]);
            } else {
                out.push(self.array::<3>(raw, scale));
            }
        }
        out
    }
}

/// Whether two numbers agree to `tol`, relative to their size (at least 1).
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// The largest side of the points' bounding box (0 for none, inf/NaN if they overflow).
pub fn extent(points: &[[f64; 3]]) -> f64 {
    (0..3)
        .map(|k| {
            let lo = points.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            let hi = points
                .iter()
                .map(|p| p[k])
                .fold(f64::NEG_INFINITY, f64::max);
            hi - lo
        })
        .fold(0.0, f64::max)
}

/// A grid cell for a model of this extent: `cell` itself when it is not a valid cell (so the
/// refusal is exercised), else no finer than 1/4 of the extent. Finer grids are exact too
/// (tests/nn_brute_force.rs checks them) but the build dominates an input's cost (it is
/// instrumented): a finer grid would cut the fuzzer's rate tenfold.
pub fn coarse_cell(cell: f64, extent: f64) -> f64 {
    if !(cell.is_finite() && cell > 0.0) || !extent.is_finite() {
        return cell;
    }
    cell.max(extent / 4.0)
}
