//! [`Projection`]: from the map's coordinates to planar metres around the track; [`BoundingBox`],
//! a box in those metres.
//!
//! Planar maps are used as they are ([`Projection::Identity`]). Lon/lat maps are projected
//! with the azimuthal equidistant projection on a sphere of radius `R` centred on the track
//! ([`Projection::AzimuthalEquidistant`]): a point at angular distance `c` and azimuth `az`
//! (clockwise from north) from the centre goes to
//!
//! ```text
//! x = R c sin(az),   y = R c cos(az)          (metres east, north of the centre)
//! ```
//!
//! Distances from the centre are exact; along a circle around the centre lengths are
//! stretched by the tangential scale factor `k(rho) = (rho/R) / sin(rho/R) ~ 1 + rho^2/(6 R^2)`,
//! and the radial scale is 1, so every length in the projection is between 1 and `k(rho_max)`
//! times its great-circle length. At `rho = 10 km` on Mars `k - 1 = 1.4e-6`: 1.4 cm over 10 km.

use serde::{Deserialize, Serialize};

/// A map projection to planar metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Projection {
    /// Planar coordinates kept as they are (a [`crate::Crs::Planar`] map).
    Identity,
    /// The azimuthal equidistant projection of a sphere (a [`crate::Crs::LonLat`] map).
    AzimuthalEquidistant {
        /// Longitude of the centre, degrees.
        centre_lon_deg: f64,
        /// Latitude of the centre, degrees.
        centre_lat_deg: f64,
        /// Radius of the sphere, metres.
        radius_m: f64,
    },
}

impl Projection {
    /// The azimuthal equidistant projection centred on a set of lon/lat positions (degrees):
    /// at the normalised mean of their unit vectors on the sphere, which is well defined
    /// across the ±180° seam and at the poles. When that mean vanishes (positions spread
    /// evenly around the sphere) the first position is the centre; with no positions, the
    /// point (0, 0).
    ///
    /// ```
    /// use downlink_map::Projection;
    /// let p = Projection::centred_on(&[[179.0, 10.0], [-179.0, 10.0]], 3_396_190.0);
    /// let Projection::AzimuthalEquidistant { centre_lon_deg, centre_lat_deg, .. } = p else {
    ///     unreachable!()
    /// };
    /// assert!((centre_lon_deg.abs() - 180.0).abs() < 1e-9);
    /// // The normalised mean of the two unit vectors lies just poleward of both.
    /// assert!((centre_lat_deg - 10.0015).abs() < 1e-4, "{centre_lat_deg}");
    /// ```
    ///
    /// # Complexity
    /// `O(n)`.
    pub fn centred_on(lonlat_deg: &[[f64; 2]], radius_m: f64) -> Projection {
        let mut sum = [0.0f64; 3];
        for p in lonlat_deg {
            let v = unit_vector(p[0], p[1]);
            for k in 0..3 {
                sum[k] += v[k];
            }
        }
        let norm = (sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]).sqrt();
        let (lon, lat) = if norm > 1e-9 * lonlat_deg.len() as f64 {
            (
                sum[1].atan2(sum[0]).to_degrees(),
                (sum[2] / norm).clamp(-1.0, 1.0).asin().to_degrees(),
            )
        } else {
            lonlat_deg.first().map_or((0.0, 0.0), |p| (p[0], p[1]))
        };
        Projection::AzimuthalEquidistant { centre_lon_deg: lon, centre_lat_deg: lat, radius_m }
    }

    /// The projected `[x, y]` in metres of a map coordinate (`[x, y]` for
    /// [`Projection::Identity`], `[lon, lat]` in degrees otherwise).
    ///
    /// The antipode of the centre, where the azimuth is undefined, goes to `[0, -pi R]`.
    pub fn forward(&self, p: [f64; 2]) -> [f64; 2] {
        let Projection::AzimuthalEquidistant { centre_lon_deg, centre_lat_deg, radius_m } = *self
        else {
            return p;
        };
        let (phi0, phi) = (centre_lat_deg.to_radians(), p[1].to_radians());
        let dlon = (p[0] - centre_lon_deg).to_radians();
        let (s0, c0) = phi0.sin_cos();
        let cphi = phi.cos();
        let half = (0.5 * dlon).sin();
        let hav = 2.0 * half * half; // 1 - cos(dlon), without cancellation
                                     // Components of the point's unit vector along east, north and up at the centre.
        let east = cphi * dlon.sin();
        let north = (phi - phi0).sin() + s0 * cphi * hav;
        let up = (phi - phi0).cos() - c0 * cphi * hav;
        let s = east.hypot(north);
        if s == 0.0 {
            return if up >= 0.0 { [0.0, 0.0] } else { [0.0, -std::f64::consts::PI * radius_m] };
        }
        let rho = radius_m * s.atan2(up);
        [rho * east / s, rho * north / s]
    }

    /// The map coordinate of a projected point: the inverse of [`Projection::forward`]
    /// (longitudes in `(-180, 180]`, or as [`Projection::forward`] got them for
    /// [`Projection::Identity`]).
    ///
    /// ```
    /// use downlink_map::Projection;
    /// let p = Projection::AzimuthalEquidistant {
    ///     centre_lon_deg: 77.45, centre_lat_deg: 18.44, radius_m: 3_396_190.0,
    /// };
    /// let lonlat = p.inverse([1234.5, -678.9]);
    /// let back = p.forward(lonlat);
    /// assert!((back[0] - 1234.5).abs() < 1e-8 && (back[1] + 678.9).abs() < 1e-8);
    /// ```
    pub fn inverse(&self, xy: [f64; 2]) -> [f64; 2] {
        let Projection::AzimuthalEquidistant { centre_lon_deg, centre_lat_deg, radius_m } = *self
        else {
            return xy;
        };
        let rho = xy[0].hypot(xy[1]);
        if rho == 0.0 {
            return [centre_lon_deg, centre_lat_deg];
        }
        let (sc, cc) = (rho / radius_m).sin_cos();
        let (se, ce) = (xy[0] / rho, xy[1] / rho);
        let (lam0, phi0) = (centre_lon_deg.to_radians(), centre_lat_deg.to_radians());
        let (s0, c0) = phi0.sin_cos();
        let (sl, cl) = lam0.sin_cos();
        // up, east and north at the centre, as Cartesian unit vectors.
        let up = [c0 * cl, c0 * sl, s0];
        let east = [-sl, cl, 0.0];
        let north = [-s0 * cl, -s0 * sl, c0];
        let v: [f64; 3] = std::array::from_fn(|k| cc * up[k] + sc * (se * east[k] + ce * north[k]));
        let lat = v[2].atan2(v[0].hypot(v[1]));
        let lon = v[1].atan2(v[0]);
        [lon.to_degrees(), lat.to_degrees()]
    }

    /// The coordinate system this projection reads.
    pub fn crs(&self) -> crate::Crs {
        match self {
            Projection::Identity => crate::Crs::Planar,
            Projection::AzimuthalEquidistant { .. } => crate::Crs::LonLat,
        }
    }
}

/// An axis-aligned box in projected metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox {
    /// Lower-left corner `[x, y]`.
    pub min: [f64; 2],
    /// Upper-right corner `[x, y]`.
    pub max: [f64; 2],
}

impl BoundingBox {
    /// The box of a set of points (min > max when there are none).
    pub fn of(points: impl IntoIterator<Item = [f64; 2]>) -> BoundingBox {
        let mut b = BoundingBox { min: [f64::INFINITY; 2], max: [f64::NEG_INFINITY; 2] };
        for p in points {
            b.min = [b.min[0].min(p[0]), b.min[1].min(p[1])];
            b.max = [b.max[0].max(p[0]), b.max[1].max(p[1])];
        }
        b
    }
}

/// The tangential scale factor of the azimuthal equidistant projection at distance `rho_m`
/// from the centre on a sphere of radius `radius_m`: `(rho/R) / sin(rho/R)` (1 at the
/// centre). Every projected length within `rho_m` of the centre is between 1 and this
/// many times its great-circle length.
///
/// ```
/// let k = downlink_map::tangential_scale(10_000.0, 3_396_190.0);
/// assert!((k - 1.0 - 1.445e-6).abs() < 1e-9);
/// ```
pub fn tangential_scale(rho_m: f64, radius_m: f64) -> f64 {
    let c = rho_m / radius_m;
    if c.abs() < 1e-4 {
        1.0 + c * c / 6.0 + 7.0 * c.powi(4) / 360.0
    } else {
        c / c.sin()
    }
}

/// Great-circle distance in metres between two lon/lat positions (degrees) on a sphere of
/// radius `radius_m`, by the haversine formula (accurate for short distances).
///
/// ```
/// // One degree of latitude on Mars.
/// let d = downlink_map::haversine_m([10.0, 0.0], [10.0, 1.0], 3_396_190.0);
/// assert!((d - 3_396_190.0 * std::f64::consts::PI / 180.0).abs() < 1e-6);
/// ```
pub fn haversine_m(a: [f64; 2], b: [f64; 2], radius_m: f64) -> f64 {
    let (p1, p2) = (a[1].to_radians(), b[1].to_radians());
    let dphi = (0.5 * (p2 - p1)).sin();
    let dlam = (0.5 * (b[0] - a[0]).to_radians()).sin();
    let h = dphi * dphi + p1.cos() * p2.cos() * dlam * dlam;
    2.0 * radius_m * h.sqrt().min(1.0).asin()
}

/// The unit vector of a lon/lat position (degrees).
fn unit_vector(lon_deg: f64, lat_deg: f64) -> [f64; 3] {
    let (sl, cl) = lon_deg.to_radians().sin_cos();
    let (sp, cp) = lat_deg.to_radians().sin_cos();
    [cp * cl, cp * sl, sp]
}
