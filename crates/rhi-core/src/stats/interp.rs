//! A bicubic interpolant on a regular grid: the Catmull–Rom spline (cubic convolution
//! with a = −½, Keys 1981) in each direction, continuous with a continuous gradient, exact
//! for quadratics inside the grid. At the grid's edge the missing neighbour is the linear
//! extrapolation of the last two values (2v₀ − v₁), so the interpolant stays exact for
//! linear functions up to the edge. Outside the grid the coordinates are clamped to it
//! (the edge's value continues).

use crate::CoreError;

/// Values on the regular grid xᵢ = x0 + i·dx (i < nx) × yⱼ = y0 + j·dy (j < ny).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid2 {
    x0: f64,
    dx: f64,
    nx: usize,
    y0: f64,
    dy: f64,
    ny: usize,
    /// Row-major: value (i, j) at index i·ny + j.
    values: Vec<f64>,
}

/// A point's cell and Catmull–Rom weights on a grid's axes ([`Grid2::stencil`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stencil {
    i: isize,
    j: isize,
    wx: [f64; 4],
    wy: [f64; 4],
}

impl Grid2 {
    /// A grid of `nx` × `ny` values (row-major, x the slow index).
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] if `values` is not nx·ny long;
    /// [`CoreError::InvalidParameter`] for fewer than 2 points in a direction or a
    /// non-positive or non-finite step; [`CoreError::NonFinite`] for a non-finite value.
    pub fn new(
        (x0, dx, nx): (f64, f64, usize),
        (y0, dy, ny): (f64, f64, usize),
        values: Vec<f64>,
    ) -> Result<Self, CoreError> {
        if values.len() != nx * ny {
            return Err(CoreError::ShapeMismatch {
                what: "grid values",
                expected: format!("{nx}·{ny} = {}", nx * ny),
                got: values.len().to_string(),
            });
        }
        for (name, n, d, o) in [("grid nx", nx, dx, x0), ("grid ny", ny, dy, y0)] {
            if n < 2 || !(d.is_finite() && d > 0.0 && o.is_finite()) {
                return Err(CoreError::InvalidParameter {
                    name,
                    value: n as f64,
                    reason: "a grid needs at least 2 points and a finite positive step",
                });
            }
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(CoreError::NonFinite {
                what: "grid values",
                index,
                value,
            });
        }
        Ok(Self {
            x0,
            dx,
            nx,
            y0,
            dy,
            ny,
            values,
        })
    }

    /// The grid's x coordinates.
    pub fn xs(&self) -> Vec<f64> {
        (0..self.nx).map(|i| self.x0 + i as f64 * self.dx).collect()
    }

    /// The grid's y coordinates.
    pub fn ys(&self) -> Vec<f64> {
        (0..self.ny).map(|j| self.y0 + j as f64 * self.dy).collect()
    }

    /// The values, row-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    fn at(&self, i: isize, j: isize) -> f64 {
        // Linear extrapolation one step beyond an edge: 2v₀ − v₁.
        let col = |i: usize, j: isize| -> f64 {
            let ny = self.ny as isize;
            let row = &self.values[i * self.ny..(i + 1) * self.ny];
            if j < 0 {
                2.0 * row[0] - row[1]
            } else if j >= ny {
                2.0 * row[self.ny - 1] - row[self.ny - 2]
            } else {
                row[j as usize]
            }
        };
        let nx = self.nx as isize;
        if i < 0 {
            2.0 * col(0, j) - col(1, j)
        } else if i >= nx {
            2.0 * col(self.nx - 1, j) - col(self.nx - 2, j)
        } else {
            col(i as usize, j)
        }
    }

    /// The interpolated value at (x, y), clamped into the grid.
    pub fn eval(&self, x: f64, y: f64) -> f64 {
        self.eval_with(&self.stencil(x, y))
    }

    /// Where (x, y) falls on this grid's axes and its interpolation weights: computed
    /// once, it evaluates every grid of the same axes at that point
    /// ([`Grid2::eval_with`]).
    pub fn stencil(&self, x: f64, y: f64) -> Stencil {
        let (i, tx) = cell(x, self.x0, self.dx, self.nx);
        let (j, ty) = cell(y, self.y0, self.dy, self.ny);
        Stencil {
            i,
            j,
            wx: catmull_rom(tx),
            wy: catmull_rom(ty),
        }
    }

    /// The interpolant at the point of `s`, a stencil of a grid with the same axes
    /// (origin, step and size on both): the same value, bit for bit, as [`Grid2::eval`]
    /// there. A stencil of other axes reads clamped (extrapolated) values, never out of
    /// bounds.
    pub fn eval_with(&self, s: &Stencil) -> f64 {
        let (i, j) = (s.i, s.j);
        let interior = i >= 1 && j >= 1 && (i as usize) + 2 < self.nx && (j as usize) + 2 < self.ny;
        let mut v = 0.0;
        if interior {
            // The same products and sums in the same order as below, without the edge
            // rules (none applies inside).
            let (i0, j0) = ((i - 1) as usize, (j - 1) as usize);
            for (a, wa) in s.wx.iter().enumerate() {
                let base = (i0 + a) * self.ny + j0;
                let row_values = &self.values[base..base + 4];
                let mut row = 0.0;
                for (wb, value) in s.wy.iter().zip(row_values) {
                    row += wb * value;
                }
                v += wa * row;
            }
            return v;
        }
        for (a, wa) in s.wx.iter().enumerate() {
            let mut row = 0.0;
            for (b, wb) in s.wy.iter().enumerate() {
                row += wb * self.at(i + a as isize - 1, j + b as isize - 1);
            }
            v += wa * row;
        }
        v
    }
}

/// The cell index and fraction of coordinate `x` on the axis x0 + k·d, k < n, clamped.
fn cell(x: f64, x0: f64, d: f64, n: usize) -> (isize, f64) {
    let u = ((x - x0) / d).clamp(0.0, (n - 1) as f64);
    let u = if u.is_nan() { 0.0 } else { u };
    let i = (u.floor() as usize).min(n - 2);
    (i as isize, u - i as f64)
}

/// The Catmull–Rom weights of the four neighbours at fraction t ∈ [0, 1].
fn catmull_rom(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interpolant the edge rules' way at every neighbour (the code before the
    /// interior's fast path).
    fn reference(g: &Grid2, x: f64, y: f64) -> f64 {
        let (i, tx) = cell(x, g.x0, g.dx, g.nx);
        let (j, ty) = cell(y, g.y0, g.dy, g.ny);
        let (wx, wy) = (catmull_rom(tx), catmull_rom(ty));
        let mut v = 0.0;
        for (a, wa) in wx.iter().enumerate() {
            let mut row = 0.0;
            for (b, wb) in wy.iter().enumerate() {
                row += wb * g.at(i + a as isize - 1, j + b as isize - 1);
            }
            v += wa * row;
        }
        v
    }

    /// `eval` and a shared stencil give the edge rules' values bit for bit: inside,
    /// at the edges (the extrapolated neighbours) and outside (clamped).
    #[test]
    fn a_shared_stencil_gives_evals_bits() {
        let (nx, ny) = (7, 5);
        let grid = |k: f64| {
            let values = (0..nx * ny)
                .map(|n| ((n as f64) * 0.37 + k).sin() * (1.0 + k))
                .collect();
            Grid2::new((-1.0, 0.5, nx), (2.0, 0.25, ny), values).unwrap()
        };
        let (a, b) = (grid(0.0), grid(1.3));
        for p in 0..400 {
            let x = -1.7 + 4.4 * f64::from(p % 20) / 19.0;
            let y = 1.6 + 1.9 * f64::from(p / 20) / 19.0;
            let s = a.stencil(x, y);
            assert_eq!(
                a.eval(x, y).to_bits(),
                reference(&a, x, y).to_bits(),
                "({x}, {y})"
            );
            assert_eq!(
                b.eval_with(&s).to_bits(),
                reference(&b, x, y).to_bits(),
                "({x}, {y})"
            );
        }
    }
}
