//! Points, segments and the polygonal perimeter, with the checks that make a polygon usable:
//! at least three distinct vertices, no vertex collinear with its neighbours, and no two
//! sides crossing.

use serde::{Deserialize, Serialize};

/// A point or vector in the plane.
pub type Vec2 = nalgebra::Vector2<f64>;

/// Relative tolerance for degeneracy tests (repeated vertices, collinearity), scaled by the
/// polygon's size.
const DEGENERACY_TOLERANCE: f64 = 1e-9;

/// A directed line segment `x_L -> x_R` as in (1); `l̂` points from `x_L` to `x_R`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub left: Vec2,
    pub right: Vec2,
}

impl Segment {
    pub fn new(left: Vec2, right: Vec2) -> Self {
        Self { left, right }
    }

    /// `ℓ = |x_R - x_L|`.
    pub fn length(&self) -> f64 {
        (self.right - self.left).norm()
    }

    /// The unit vector `l̂ = (x_R - x_L) / |x_R - x_L|` of (1).
    pub fn unit(&self) -> Vec2 {
        (self.right - self.left) / self.length()
    }

    /// The point at arc length `along` from `x_L` (not clamped).
    pub fn point_at(&self, along: f64) -> Vec2 {
        self.left + self.unit() * along
    }

    /// Arc length of the projection of `p` onto the line, measured from `x_L`.
    #[inline]
    pub fn along(&self, p: &Vec2) -> f64 {
        (p - self.left).dot(&self.unit())
    }

    /// Distance from `p` to the closed segment.
    pub fn distance_to(&self, p: &Vec2) -> f64 {
        let t = self.along(p).clamp(0.0, self.length());
        (p - self.point_at(t)).norm()
    }

    /// The midpoint `(x_L + x_R) / 2`.
    pub fn midpoint(&self) -> Vec2 {
        (self.left + self.right) / 2.0
    }
}

/// Twice the signed area of the triangle `a, b, c` (positive when counter-clockwise).
pub fn cross(a: &Vec2, b: &Vec2, c: &Vec2) -> f64 {
    (b - a).perp(&(c - a))
}

/// Where the segments `p0 -> p1` and `a -> b` meet, as the fractions `(t, u)` along each
/// (`p0 + t (p1 - p0) = a + u (b - a)`, both in `[0, 1]`). Parallel segments never meet here.
pub fn segment_intersection(p0: &Vec2, p1: &Vec2, a: &Vec2, b: &Vec2) -> Option<(f64, f64)> {
    let r = p1 - p0;
    let q = b - a;
    let denom = r.perp(&q);
    if denom == 0.0 {
        return None;
    }
    let w = a - p0;
    let t = w.perp(&q) / denom;
    let u = w.perp(&r) / denom;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)).then_some((t, u))
}

/// Why a list of vertices is not a usable perimeter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolygonError {
    #[error("the perimeter needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    #[error("vertex {index} is not a finite point")]
    NonFinite { index: usize },
    #[error("vertices {first} and {second} are the same point")]
    Repeated { first: usize, second: usize },
    #[error("vertex {index} is collinear with its neighbours (sides {before} and {index} are on one line)")]
    Collinear { index: usize, before: usize },
    #[error("the perimeter crosses itself: sides {first} and {second} intersect")]
    SelfIntersecting { first: usize, second: usize },
}

/// A simple polygon: side `k` runs from `vertices[k]` to `vertices[(k + 1) % n]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Polygon {
    vertices: Vec<Vec2>,
}

impl Polygon {
    /// Validates the vertices: at least 3, finite, pairwise distinct, none collinear with its
    /// neighbours, and no two sides meeting except adjacent ones at their shared vertex.
    pub fn new(vertices: Vec<Vec2>) -> Result<Self, PolygonError> {
        let n = vertices.len();
        if n < 3 {
            return Err(PolygonError::TooFewVertices(n));
        }
        if let Some(index) = vertices.iter().position(|v| !(v.x.is_finite() && v.y.is_finite())) {
            return Err(PolygonError::NonFinite { index });
        }
        let polygon = Self { vertices };
        polygon.check_repeated()?;
        polygon.check_collinear()?;
        polygon.check_simple()?;
        Ok(polygon)
    }

    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    pub fn side_count(&self) -> usize {
        self.vertices.len()
    }

    /// Side `k`, from vertex `k` to vertex `k + 1` (cyclically).
    pub fn side(&self, k: usize) -> Segment {
        let n = self.vertices.len();
        Segment::new(self.vertices[k % n], self.vertices[(k + 1) % n])
    }

    pub fn sides(&self) -> impl Iterator<Item = Segment> + '_ {
        (0..self.side_count()).map(|k| self.side(k))
    }

    /// The total length of the perimeter.
    pub fn perimeter_length(&self) -> f64 {
        self.sides().map(|s| s.length()).sum()
    }

    /// The first side that holds both `p` and `q` within `tolerance`, if any.
    pub fn side_containing(&self, p: &Vec2, q: &Vec2, tolerance: f64) -> Option<usize> {
        (0..self.side_count()).find(|&k| {
            let side = self.side(k);
            side.distance_to(p) <= tolerance && side.distance_to(q) <= tolerance
        })
    }

    /// Whether `p` is strictly inside (even-odd rule).
    pub fn contains(&self, p: &Vec2) -> bool {
        let mut inside = false;
        for side in self.sides() {
            let (a, b) = (side.left, side.right);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    fn scale(&self) -> f64 {
        self.vertices.iter().map(|v| v.abs().max()).fold(1.0, f64::max)
    }

    fn check_repeated(&self) -> Result<(), PolygonError> {
        let tol = DEGENERACY_TOLERANCE * self.scale();
        let mut order: Vec<usize> = (0..self.vertices.len()).collect();
        order.sort_by(|&i, &j| self.vertices[i].x.total_cmp(&self.vertices[j].x));
        for (pos, &i) in order.iter().enumerate() {
            for &j in &order[pos + 1..] {
                if self.vertices[j].x - self.vertices[i].x > tol {
                    break;
                }
                if (self.vertices[i] - self.vertices[j]).norm() <= tol {
                    return Err(PolygonError::Repeated { first: i.min(j), second: i.max(j) });
                }
            }
        }
        Ok(())
    }

    fn check_collinear(&self) -> Result<(), PolygonError> {
        let n = self.vertices.len();
        for index in 0..n {
            let before = (index + n - 1) % n;
            let (a, b, c) = (&self.vertices[before], &self.vertices[index], &self.vertices[(index + 1) % n]);
            let area = cross(a, b, c).abs();
            if area <= DEGENERACY_TOLERANCE * (b - a).norm() * (c - b).norm() {
                return Err(PolygonError::Collinear { index, before });
            }
        }
        Ok(())
    }

    /// Sweep over the sides sorted by their smallest x; only sides whose x-ranges overlap are
    /// tested against each other.
    fn check_simple(&self) -> Result<(), PolygonError> {
        let n = self.side_count();
        let x_range = |k: usize| {
            let s = self.side(k);
            (s.left.x.min(s.right.x), s.left.x.max(s.right.x))
        };
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&i, &j| x_range(i).0.total_cmp(&x_range(j).0));
        let mut active: Vec<usize> = Vec::new();
        for &k in &order {
            let (lo, _) = x_range(k);
            active.retain(|&j| x_range(j).1 >= lo);
            for &j in &active {
                if self.sides_meet(j, k) {
                    return Err(PolygonError::SelfIntersecting { first: j.min(k), second: j.max(k) });
                }
            }
            active.push(k);
        }
        Ok(())
    }

    /// Whether sides `i` and `j` meet anywhere other than at the vertex adjacent sides share.
    fn sides_meet(&self, i: usize, j: usize) -> bool {
        let n = self.side_count();
        let (a, b) = (self.side(i), self.side(j));
        let adjacent = (i + 1) % n == j || (j + 1) % n == i;
        if adjacent {
            // Adjacent, non-collinear sides share exactly one vertex; they overlap only if
            // the far vertex of one lies on the other (a spike), which `check_collinear`
            // has already refused.
            return false;
        }
        if segment_intersection(&a.left, &a.right, &b.left, &b.right).is_some() {
            return true;
        }
        // Parallel (possibly collinear, overlapping) sides.
        let tol = DEGENERACY_TOLERANCE * self.scale();
        a.distance_to(&b.left) <= tol
            || a.distance_to(&b.right) <= tol
            || b.distance_to(&a.left) <= tol
            || b.distance_to(&a.right) <= tol
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    /// paper-notes 1: the corrected Fig. 2 polygon.
    pub(crate) fn paper_polygon() -> Polygon {
        Polygon::new(vec![v(-6.0, 5.196152), v(-3.0, 0.0), v(3.0, 0.0), v(6.0, 5.196152), v(0.0, 3.464102)])
            .unwrap()
    }

    #[test]
    fn paper_polygon_side_lengths() {
        let p = paper_polygon();
        let lengths: Vec<f64> = p.sides().map(|s| s.length()).collect();
        for (got, want) in lengths.iter().zip([6.0, 6.0, 6.0, 6.245, 6.245]) {
            assert!((got - want).abs() < 1e-3, "{lengths:?}");
        }
        assert!(p.contains(&v(0.0, 1.0)));
        assert!(!p.contains(&v(0.0, 4.0)), "the reflex vertex makes (0, 4) outside");
    }

    #[test]
    fn refuses_degenerate_polygons() {
        assert_eq!(Polygon::new(vec![v(0.0, 0.0), v(1.0, 0.0)]), Err(PolygonError::TooFewVertices(2)));
        assert_eq!(
            Polygon::new(vec![v(0.0, 0.0), v(1.0, 0.0), v(f64::NAN, 1.0)]),
            Err(PolygonError::NonFinite { index: 2 })
        );
        assert_eq!(
            Polygon::new(vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(1.0, 0.0)]),
            Err(PolygonError::Repeated { first: 1, second: 3 })
        );
        assert!(matches!(
            Polygon::new(vec![v(0.0, 0.0), v(1.0, 0.0), v(2.0, 0.0), v(1.0, 1.0)]),
            Err(PolygonError::Collinear { index: 1, .. })
        ));
        // A bow tie.
        assert!(matches!(
            Polygon::new(vec![v(0.0, 0.0), v(1.0, 1.0), v(1.0, 0.0), v(0.0, 1.0)]),
            Err(PolygonError::SelfIntersecting { .. })
        ));
    }

    #[test]
    fn intersection_fractions() {
        let (t, u) = segment_intersection(&v(0.0, -1.0), &v(0.0, 1.0), &v(-1.0, 0.0), &v(3.0, 0.0)).unwrap();
        assert!((t - 0.5).abs() < 1e-12 && (u - 0.25).abs() < 1e-12);
        assert!(segment_intersection(&v(0.0, 1.0), &v(0.0, 2.0), &v(-1.0, 0.0), &v(1.0, 0.0)).is_none());
    }
}
