//! The azimuthal equidistant projection: lengths against great-circle distances, the
//! documented error bound, and the inverse.

use downlink_map::{haversine_m, tangential_scale, Projection, MARS_RADIUS_M};
use rand::{Rng, SeedableRng};

fn centre(lon: f64, lat: f64) -> Projection {
    Projection::AzimuthalEquidistant {
        centre_lon_deg: lon,
        centre_lat_deg: lat,
        radius_m: MARS_RADIUS_M,
    }
}

/// A random lon/lat within `max_m` of the centre (by the exact inverse).
fn random_point(p: &Projection, rng: &mut impl Rng, max_m: f64) -> [f64; 2] {
    let r = max_m * rng.gen::<f64>().sqrt();
    let t = rng.gen::<f64>() * std::f64::consts::TAU;
    p.inverse([r * t.cos(), r * t.sin()])
}

#[test]
fn projected_distances_are_within_the_documented_factor_of_great_circle_distances() {
    let k = tangential_scale(10_000.0, MARS_RADIUS_M);
    // The documented figure: 1.4e-6 relative at 10 km, 1.4 cm over 10 km.
    assert!((k - 1.0 - 1.445e-6).abs() < 1e-9, "{}", k - 1.0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut worst: f64 = 0.0;
    for (lon, lat) in [(77.45, 18.44), (137.4, -4.6), (-170.0, 80.0), (359.0, 0.0), (10.0, -89.0)] {
        let p = centre(lon, lat);
        for _ in 0..2000 {
            let (a, b) =
                (random_point(&p, &mut rng, 10_000.0), random_point(&p, &mut rng, 10_000.0));
            let gc = haversine_m(a, b, MARS_RADIUS_M);
            if gc < 1.0 {
                continue;
            }
            let (pa, pb) = (p.forward(a), p.forward(b));
            let d = (pa[0] - pb[0]).hypot(pa[1] - pb[1]);
            let rel = d / gc - 1.0;
            assert!(rel >= -1e-10, "{a:?} {b:?}: projected {d} < great circle {gc}");
            assert!(
                rel <= k - 1.0 + 1e-10,
                "{a:?} {b:?}: relative error {rel:.3e} > {:.3e}",
                k - 1.0
            );
            worst = worst.max(rel);
        }
    }
    // The bound is nearly reached by pairs near the edge of the disc.
    assert!(worst > 0.5 * (k - 1.0), "{worst:.3e}");
}

#[test]
fn distances_from_the_centre_are_exact_and_the_tangential_scale_is_as_documented() {
    let p = centre(77.45, 18.44);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    for _ in 0..500 {
        let a = random_point(&p, &mut rng, 50_000.0);
        let xy = p.forward(a);
        let gc = haversine_m([77.45, 18.44], a, MARS_RADIUS_M);
        assert!((xy[0].hypot(xy[1]) - gc).abs() < 1e-8 * gc.max(1.0));
    }
    // A short arc of the circle at rho = 10 km: projected length / spherical length = k.
    let rho = 10_000.0;
    let c = rho / MARS_RADIUS_M;
    let (t0, t1): (f64, f64) = (0.3, 0.3 + 1e-3);
    let a = p.inverse([rho * t0.cos(), rho * t0.sin()]);
    let b = p.inverse([rho * t1.cos(), rho * t1.sin()]);
    let spherical = haversine_m(a, b, MARS_RADIUS_M);
    let projected = 2.0 * rho * (0.5e-3f64).sin();
    let k = projected / spherical;
    assert!((k - c / c.sin()).abs() < 1e-9, "{k} vs {}", c / c.sin());
}

#[test]
fn inverse_undoes_forward_across_the_seam_and_near_the_poles() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for (lon, lat) in [(179.9, 0.0), (-179.9, 30.0), (0.0, 89.9), (200.0, -45.0)] {
        let p = centre(lon, lat);
        for _ in 0..200 {
            let xy = [rng.gen_range(-20_000.0..20_000.0), rng.gen_range(-20_000.0..20_000.0)];
            let back = p.forward(p.inverse(xy));
            assert!(
                (back[0] - xy[0]).abs() < 1e-7 && (back[1] - xy[1]).abs() < 1e-7,
                "{xy:?} {back:?}"
            );
        }
    }
    // Longitudes in 0..360 and -180..180 are the same points.
    let p = centre(-170.0, 10.0);
    let (a, b) = (p.forward([190.0, 10.5]), p.forward([-170.0, 10.5]));
    assert!((a[0] - b[0]).abs() < 1e-8 && (a[1] - b[1]).abs() < 1e-8);
    // The centre and east/north directions.
    let p = centre(30.0, 0.0);
    assert_eq!(p.forward([30.0, 0.0]), [0.0, 0.0]);
    let east = p.forward([30.01, 0.0]);
    assert!(east[0] > 0.0 && east[1].abs() < 1e-9);
    let north = p.forward([30.0, 0.01]);
    assert!(north[1] > 0.0 && north[0].abs() < 1e-9);
}

#[test]
fn the_track_centre_is_the_mean_direction() {
    let Projection::AzimuthalEquidistant { centre_lon_deg, centre_lat_deg, .. } =
        Projection::centred_on(&[[10.0, 0.0], [20.0, 0.0]], MARS_RADIUS_M)
    else {
        unreachable!()
    };
    assert!((centre_lon_deg - 15.0).abs() < 1e-12 && centre_lat_deg.abs() < 1e-12);
    // Antipodal points: the mean vanishes, the first point is the centre.
    let p = Projection::centred_on(&[[0.0, 0.0], [180.0, 0.0]], MARS_RADIUS_M);
    assert_eq!(p, centre(0.0, 0.0));
    assert_eq!(Projection::Identity.forward([3.0, 4.0]), [3.0, 4.0]);
}
