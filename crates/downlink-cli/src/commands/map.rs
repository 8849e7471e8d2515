//! The flags shared by every command that places images on a unit map: the map's own
//! options, where the positions are, and (for the planning commands) `--map` and
//! `--map-trust`.

use anyhow::Result;
use downlink::hmm::Evidence;
use downlink::io::Table;
use downlink::map::{
    apply_map_evidence, Crs, MapEvidence, MapParams, MapTrust, PositionParams, Positions,
    ProjectedMap, UnitMap, MARS_RADIUS_M,
};
use downlink::plan::MapSource;
use std::path::PathBuf;

/// Coordinates of the map and the positions.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrsName {
    /// Planar metres (x east, y north)
    Planar,
    /// Longitude and latitude in degrees on a sphere of --body-radius
    Lonlat,
}

/// How the map is read and where each image's position is.
#[derive(clap::Args, Debug, Clone)]
pub struct MapOptions {
    /// Feature property that names the unit
    #[arg(long, value_name = "NAME", default_value = "unit")]
    pub unit_property: String,
    /// Coordinates of map and positions: planar metres, or lon/lat degrees (projected
    /// azimuthally about the track)
    #[arg(long, value_enum, default_value = "planar")]
    pub crs: CrsName,
    /// Radius of the sphere for --crs lonlat, in metres (default: Mars)
    #[arg(long, value_name = "METRES", default_value_t = MARS_RADIUS_M)]
    pub body_radius: f64,
    /// Position columns X,Y (default: easting,northing if present, else x,y, else lon,lat)
    #[arg(long, value_name = "X,Y", value_parser = parse_pair)]
    pub position_columns: Option<(String, String)>,
    /// Column with each image's localisation sigma in metres
    #[arg(long, value_name = "NAME", conflicts_with = "position_sigma")]
    pub sigma_column: Option<String>,
    /// One localisation sigma for every image, in metres
    #[arg(long, value_name = "METRES")]
    pub position_sigma: Option<f64>,
}

/// `X,Y` as two column names.
fn parse_pair(s: &str) -> std::result::Result<(String, String), String> {
    match s.split_once(',') {
        Some((x, y)) if !x.trim().is_empty() && !y.trim().is_empty() && !y.contains(',') => {
            Ok((x.trim().to_owned(), y.trim().to_owned()))
        }
        _ => Err(format!("expected two column names X,Y, got {s:?}")),
    }
}

impl MapOptions {
    /// The map's reading parameters.
    pub fn map_params(&self) -> MapParams {
        MapParams {
            unit_property: self.unit_property.clone(),
            crs: match self.crs {
                CrsName::Planar => Crs::Planar,
                CrsName::Lonlat => Crs::LonLat,
            },
            body_radius_m: self.body_radius,
        }
    }

    /// Where the positions are; one of --position-sigma and --sigma-column is required.
    pub fn position_params(&self) -> Result<PositionParams> {
        if self.position_sigma.is_none() && self.sigma_column.is_none() {
            anyhow::bail!(
                "give the positions' localisation uncertainty: --position-sigma METRES or \
                 --sigma-column NAME"
            );
        }
        Ok(PositionParams {
            position_columns: self.position_columns.clone(),
            sigma_column: self.sigma_column.clone(),
            position_sigma_m: self.position_sigma,
        })
    }
}

/// `--map` and `--map-trust` with the map's options, for the planning commands.
#[derive(clap::Args, Debug, Clone)]
pub struct MapEvidenceArgs {
    /// Geologists' unit map (GeoJSON FeatureCollection of Polygon/MultiPolygon features): each
    /// image's unit probabilities at its position, mixed with uniform by --map-trust, multiply
    /// its evidence; positions come from the manifest or traverse (see --position-columns)
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// Weight W of the map's evidence in [0, 1], or `auto` (the weight the traverse
    /// supports, at most 0.95)
    #[arg(long, value_name = "W", default_value = "0.25", requires = "map")]
    pub map_trust: MapTrust,
    #[command(flatten)]
    pub options: MapOptions,
}

/// A traverse placed on the map.
pub struct Placed {
    /// The map, projected with the track.
    pub map: ProjectedMap,
    /// The images' positions in the projection.
    pub positions: Positions,
}

impl MapEvidenceArgs {
    /// The map and the rows' positions, when `--map` is given.
    pub fn place(&self, table: &Table) -> Result<Option<Placed>> {
        let Some(path) = &self.map else { return Ok(None) };
        let map = UnitMap::read(path, &self.options.map_params())?;
        let track =
            downlink::map::Track::from_table(table, map.crs(), &self.options.position_params()?)?;
        let (map, positions) = map.place(&track)?;
        Ok(Some(Placed { map, positions }))
    }

    /// The map with the positions' parameters and the trust, for [`downlink::plan::from_images`],
    /// when `--map` is given.
    pub fn source(&self) -> Result<Option<MapSource>> {
        let Some(path) = &self.map else { return Ok(None) };
        Ok(Some(MapSource {
            map: UnitMap::read(path, &self.options.map_params())?,
            positions: self.options.position_params()?,
            trust: self.map_trust,
        }))
    }

    /// Multiplies the map's evidence into `evidence` (states named `states`), when placed.
    pub fn apply(
        &self,
        placed: Option<&Placed>,
        evidence: &mut Evidence,
        states: &[String],
    ) -> Result<Option<MapEvidence>> {
        let Some(p) = placed else { return Ok(None) };
        Ok(Some(apply_map_evidence(&p.map, &p.positions, evidence, states, self.map_trust)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use downlink::map::DEFAULT_MAP_TRUST;

    /// `--map-trust`'s default is the library's.
    #[test]
    fn the_default_trust_is_the_library_default() {
        let parsed: MapTrust = "0.25".parse().unwrap();
        assert_eq!(parsed, DEFAULT_MAP_TRUST);
        assert_eq!(parse_pair("easting, northing").unwrap(), ("easting".into(), "northing".into()));
        assert!(
            parse_pair("x").is_err() && parse_pair("x,y,z").is_err() && parse_pair(",y").is_err()
        );
    }
}
