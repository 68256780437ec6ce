//! VTK XML PolyData writers (`.vtp`) for particles and walls, in either
//! encoding `output.vtk_encoding` names:
//!
//! - `binary` (the default): every array in one `<AppendedData
//!   encoding="raw">` block after the XML, each as a little-endian `UInt64`
//!   byte count followed by the values (`header_type="UInt64"`), which
//!   ParaView and VTK read directly;
//! - `ascii`: the values as text inside each `<DataArray>`.
//!
//! Walls go into their own file per frame (`walls_NNNNN.vtp`, one polyline
//! per wall, closed walls repeating their first vertex) and into the `.pvd`
//! collection as part 1 beside the particles' part 0, so ParaView shows both
//! as blocks of one time series.

use std::fmt::Write as _;

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::output::ParticleFrame;

/// `output.vtk_encoding`: how the `.vtp` arrays are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VtkEncoding {
    /// Raw little-endian values in an appended block.
    #[default]
    Binary,
    /// Text.
    Ascii,
}

/// The values of one data array.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// `Float32`.
    F32(Vec<f32>),
    /// `Float64`.
    F64(Vec<f64>),
    /// `UInt32`.
    U32(Vec<u32>),
    /// `Int64`.
    I64(Vec<i64>),
}

impl Values {
    fn type_name(&self) -> &'static str {
        match self {
            Self::F32(_) => "Float32",
            Self::F64(_) => "Float64",
            Self::U32(_) => "UInt32",
            Self::I64(_) => "Int64",
        }
    }

    fn len(&self) -> usize {
        match self {
            Self::F32(v) => v.len(),
            Self::F64(v) => v.len(),
            Self::U32(v) => v.len(),
            Self::I64(v) => v.len(),
        }
    }

    fn bytes(&self, out: &mut Vec<u8>) {
        match self {
            Self::F32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Self::F64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Self::U32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Self::I64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        }
    }

    fn text(&self, s: &mut String) {
        fn join<T: std::fmt::Display>(s: &mut String, v: &[T]) {
            for x in v {
                let _ = write!(s, "{x} ");
            }
        }
        match self {
            Self::F32(v) => join(s, v),
            Self::F64(v) => join(s, v),
            Self::U32(v) => join(s, v),
            Self::I64(v) => join(s, v),
        }
    }
}

/// A named array with its component count.
struct Array {
    name: &'static str,
    components: u32,
    values: Values,
}

/// The `.vtp` document being assembled: XML text plus, in binary, the
/// appended bytes the arrays' offsets point into.
struct Writer {
    encoding: VtkEncoding,
    xml: String,
    appended: Vec<u8>,
}

impl Writer {
    fn new(encoding: VtkEncoding, time: f64) -> Self {
        let mut xml = String::from("<?xml version=\"1.0\"?>\n");
        xml.push_str(
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n",
        );
        let mut writer = Self {
            encoding,
            xml,
            appended: Vec::new(),
        };
        // The time is one value: always text, which every reader takes in FieldData.
        let _ = writeln!(
            writer.xml,
            "    <FieldData>\n        <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{time}</DataArray>\n    </FieldData>"
        );
        writer
    }

    fn array(&mut self, a: &Array) {
        let kind = a.values.type_name();
        let (name, components) = (a.name, a.components);
        let tuples = a.values.len() / components.max(1) as usize;
        match self.encoding {
            VtkEncoding::Ascii => {
                let _ = write!(
                    self.xml,
                    "        <DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{components}\" NumberOfTuples=\"{tuples}\" format=\"ascii\">"
                );
                a.values.text(&mut self.xml);
                self.xml.push_str("</DataArray>\n");
            }
            VtkEncoding::Binary => {
                let offset = self.appended.len();
                let mut bytes = Vec::with_capacity(a.values.len() * 8);
                a.values.bytes(&mut bytes);
                self.appended
                    .extend_from_slice(&(bytes.len() as u64).to_le_bytes());
                self.appended.extend_from_slice(&bytes);
                let _ = writeln!(
                    self.xml,
                    "        <DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{components}\" NumberOfTuples=\"{tuples}\" format=\"appended\" offset=\"{offset}\"/>"
                );
            }
        }
    }

    fn finish(mut self) -> Vec<u8> {
        self.xml.push_str("  </PolyData>\n");
        let mut out = Vec::new();
        if self.encoding == VtkEncoding::Binary {
            self.xml.push_str("  <AppendedData encoding=\"raw\">\n   _");
            out.reserve(self.xml.len() + self.appended.len() + 32);
            out.extend_from_slice(self.xml.as_bytes());
            out.extend_from_slice(&self.appended);
            out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        } else {
            self.xml.push_str("</VTKFile>\n");
            out = self.xml.into_bytes();
        }
        out
    }
}

fn xyz(points: impl Iterator<Item = Vec2>) -> Values {
    Values::F32(points.flat_map(|p| [p.x, p.y, 0.0]).collect())
}

/// One frame's particles: points with one vertex cell each, and point data
/// `velocity` (3 components), `density`, `pressure`, `speed`, `vorticity`
/// (when given one value per particle) and `id`.
pub fn particles(frame: &ParticleFrame<'_>, time: f64, encoding: VtkEncoding) -> Vec<u8> {
    let n = frame.positions.len();
    let mut w = Writer::new(encoding, time);
    let _ = writeln!(
        w.xml,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    w.xml
        .push_str("      <PointData Scalars=\"density\" Vectors=\"velocity\">\n");
    let mut arrays = vec![
        Array {
            name: "velocity",
            components: 3,
            values: xyz(frame.velocities.iter().copied()),
        },
        Array {
            name: "density",
            components: 1,
            values: Values::F32(frame.densities.to_vec()),
        },
        Array {
            name: "pressure",
            components: 1,
            values: Values::F32(frame.pressures.to_vec()),
        },
        Array {
            name: "speed",
            components: 1,
            values: Values::F32(frame.velocities.iter().map(|v| v.length()).collect()),
        },
    ];
    if frame.vorticity.len() == n {
        arrays.push(Array {
            name: "vorticity",
            components: 1,
            values: Values::F32(frame.vorticity.to_vec()),
        });
    }
    arrays.push(Array {
        name: "id",
        components: 1,
        values: Values::U32(frame.ids.to_vec()),
    });
    for a in &arrays {
        w.array(a);
    }
    w.xml.push_str("      </PointData>\n      <Points>\n");
    w.array(&Array {
        name: "position",
        components: 3,
        values: xyz(frame.positions.iter().copied()),
    });
    w.xml.push_str("      </Points>\n      <Verts>\n");
    cells(&mut w, (0..n as i64).collect(), (1..=n as i64).collect());
    w.xml.push_str("      </Verts>\n    </Piece>\n");
    w.finish()
}

fn cells(w: &mut Writer, connectivity: Vec<i64>, offsets: Vec<i64>) {
    w.array(&Array {
        name: "connectivity",
        components: 1,
        values: Values::I64(connectivity),
    });
    w.array(&Array {
        name: "offsets",
        components: 1,
        values: Values::I64(offsets),
    });
}

/// The walls now: one polyline per wall (a closed wall repeats its first
/// vertex at the end), with cell data `wall` (the wall's index in the scene).
pub fn walls(outlines: &[(Vec<Vec2>, bool)], time: f64, encoding: VtkEncoding) -> Vec<u8> {
    let mut points = Vec::new();
    let mut connectivity = Vec::new();
    let mut offsets = Vec::new();
    let mut index = Vec::new();
    for (k, (vertices, closed)) in outlines.iter().enumerate() {
        if vertices.len() < 2 {
            continue;
        }
        let first = points.len() as i64;
        points.extend_from_slice(vertices);
        connectivity.extend(first..first + vertices.len() as i64);
        if *closed {
            connectivity.push(first);
        }
        offsets.push(connectivity.len() as i64);
        index.push(k as u32);
    }
    let (n, lines) = (points.len(), offsets.len());
    let mut w = Writer::new(encoding, time);
    let _ = writeln!(
        w.xml,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"{lines}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    w.xml.push_str("      <CellData Scalars=\"wall\">\n");
    w.array(&Array {
        name: "wall",
        components: 1,
        values: Values::U32(index),
    });
    w.xml.push_str("      </CellData>\n      <Points>\n");
    w.array(&Array {
        name: "position",
        components: 3,
        values: xyz(points.into_iter()),
    });
    w.xml.push_str("      </Points>\n      <Lines>\n");
    cells(&mut w, connectivity, offsets);
    w.xml.push_str("      </Lines>\n    </Piece>\n");
    w.finish()
}

/// A ParaView collection of `(time, part, relative file name)`: part 0 the
/// particles, part 1 the walls.
pub fn pvd(entries: &[(f64, u32, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (time, part, file) in entries {
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{time}\" group=\"\" part=\"{part}\" file=\"{file}\"/>"
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

/// A small reader for the files this module writes (tests and checks):
/// every `<DataArray>` by name, decoded from either encoding.
pub fn read_arrays(bytes: &[u8]) -> Result<Vec<(String, Values)>, String> {
    let marker = b"<AppendedData encoding=\"raw\">";
    let (xml, data) = match find(bytes, marker) {
        Some(at) => {
            let rest = &bytes[at + marker.len()..];
            let underscore = rest
                .iter()
                .position(|&b| b == b'_')
                .ok_or("no `_` after <AppendedData>")?;
            (&bytes[..at], Some(&rest[underscore + 1..]))
        }
        None => (bytes, None),
    };
    let xml = std::str::from_utf8(xml).map_err(|e| e.to_string())?;
    let mut arrays = Vec::new();
    for chunk in xml.split("<DataArray ").skip(1) {
        let tag_end = chunk.find('>').ok_or("unterminated <DataArray>")?;
        // A leading space, so that every attribute is found as ` key="`.
        let tag = format!(" {}", &chunk[..tag_end]);
        let attribute = |key: &str| -> Option<&str> {
            let start = tag.find(&format!(" {key}=\""))? + key.len() + 3;
            let len = tag[start..].find('"')?;
            Some(&tag[start..start + len])
        };
        let kind = attribute("type").ok_or("a DataArray without a type")?;
        let name = attribute("Name").ok_or("a DataArray without a Name")?;
        let format = attribute("format").ok_or("a DataArray without a format")?;
        let values = match format {
            "ascii" => {
                let body = &chunk[tag_end + 1..];
                let body = &body[..body.find("</DataArray>").ok_or("unterminated array")?];
                parse_text(kind, body)?
            }
            "appended" => {
                let data = data.ok_or("format=\"appended\" without <AppendedData>")?;
                let offset: usize = attribute("offset")
                    .ok_or("no offset")?
                    .parse()
                    .map_err(|_| "bad offset")?;
                let header = data.get(offset..offset + 8).ok_or("offset past the data")?;
                let len = u64::from_le_bytes(header.try_into().map_err(|_| "header")?) as usize;
                let raw = data
                    .get(offset + 8..offset + 8 + len)
                    .ok_or("array past the data")?;
                parse_raw(kind, raw)?
            }
            other => return Err(format!("unknown format {other}")),
        };
        arrays.push((name.to_string(), values));
    }
    Ok(arrays)
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

fn parse_text(kind: &str, body: &str) -> Result<Values, String> {
    fn all<T: std::str::FromStr>(body: &str) -> Result<Vec<T>, String> {
        body.split_whitespace()
            .map(|t| t.parse().map_err(|_| format!("bad value {t}")))
            .collect()
    }
    Ok(match kind {
        "Float32" => Values::F32(all(body)?),
        "Float64" => Values::F64(all(body)?),
        "UInt32" => Values::U32(all(body)?),
        "Int64" => Values::I64(all(body)?),
        other => return Err(format!("unknown type {other}")),
    })
}

fn parse_raw(kind: &str, raw: &[u8]) -> Result<Values, String> {
    macro_rules! decode {
        ($t:ty, $n:expr) => {
            raw.chunks_exact($n)
                .map(|c| <$t>::from_le_bytes(c.try_into().unwrap_or([0; $n])))
                .collect()
        };
    }
    Ok(match kind {
        "Float32" => Values::F32(decode!(f32, 4)),
        "Float64" => Values::F64(decode!(f64, 8)),
        "UInt32" => Values::U32(decode!(u32, 4)),
        "Int64" => Values::I64(decode!(i64, 8)),
        other => return Err(format!("unknown type {other}")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Positions, velocities, densities, pressures, vorticity, ids.
    type Fields = (Vec<Vec2>, Vec<Vec2>, Vec<f32>, Vec<f32>, Vec<f32>, Vec<u32>);

    fn frame_data() -> Fields {
        let positions: Vec<Vec2> = (0..7)
            .map(|k| Vec2::new(0.1 * k as f32 + 0.013, -0.37 * k as f32))
            .collect();
        let velocities = (0..7)
            .map(|k| Vec2::new(1.0 / (k as f32 + 3.0), -2.5 * k as f32))
            .collect();
        let densities = (0..7).map(|k| 1000.0 + 0.123 * k as f32).collect();
        let pressures = (0..7).map(|k| 98.1 * k as f32 - 3.0).collect();
        let vorticity = (0..7).map(|k| 0.5 - k as f32).collect();
        let ids = (0..7).map(|k| 40 + 3 * k).collect();
        (positions, velocities, densities, pressures, vorticity, ids)
    }

    fn get<'a>(arrays: &'a [(String, Values)], name: &str) -> &'a Values {
        &arrays
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no array {name}"))
            .1
    }

    #[test]
    fn a_binary_particle_file_parses_back_to_the_same_fields() {
        let (x, v, d, p, w, ids) = frame_data();
        let frame = ParticleFrame {
            positions: &x,
            velocities: &v,
            densities: &d,
            pressures: &p,
            vorticity: &w,
            ids: &ids,
        };
        for encoding in [VtkEncoding::Binary, VtkEncoding::Ascii] {
            let bytes = particles(&frame, 0.25, encoding);
            let text_part = String::from_utf8_lossy(&bytes[..200.min(bytes.len())]).into_owned();
            assert!(text_part.starts_with("<?xml"), "{encoding:?}");
            assert_eq!(
                find(&bytes, b"<AppendedData encoding=\"raw\">").is_some(),
                encoding == VtkEncoding::Binary
            );
            let arrays = read_arrays(&bytes).expect("parses");
            assert_eq!(get(&arrays, "TimeValue"), &Values::F64(vec![0.25]));
            assert_eq!(get(&arrays, "position"), &xyz(x.iter().copied()));
            assert_eq!(get(&arrays, "velocity"), &xyz(v.iter().copied()));
            assert_eq!(get(&arrays, "density"), &Values::F32(d.clone()));
            assert_eq!(get(&arrays, "pressure"), &Values::F32(p.clone()));
            assert_eq!(get(&arrays, "vorticity"), &Values::F32(w.clone()));
            assert_eq!(get(&arrays, "id"), &Values::U32(ids.clone()));
            assert_eq!(
                get(&arrays, "offsets"),
                &Values::I64((1..=7).collect::<Vec<i64>>())
            );
        }
    }

    #[test]
    fn walls_are_polylines_and_a_closed_wall_returns_to_its_first_vertex() {
        let outlines = vec![
            (vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y], true),
            (vec![Vec2::new(2.0, 0.0), Vec2::new(3.0, 0.5)], false),
            (vec![Vec2::new(9.0, 9.0)], false),
        ];
        for encoding in [VtkEncoding::Binary, VtkEncoding::Ascii] {
            let bytes = walls(&outlines, 1.0, encoding);
            let head = String::from_utf8_lossy(&bytes).into_owned();
            assert!(head.contains("NumberOfPoints=\"6\""));
            assert!(head.contains("NumberOfLines=\"2\""));
            let arrays = read_arrays(&bytes).expect("parses");
            assert_eq!(
                get(&arrays, "connectivity"),
                &Values::I64(vec![0, 1, 2, 3, 0, 4, 5])
            );
            assert_eq!(get(&arrays, "offsets"), &Values::I64(vec![5, 7]));
            assert_eq!(get(&arrays, "wall"), &Values::U32(vec![0, 1]));
        }
    }

    #[test]
    fn the_collection_names_each_part() {
        let s = pvd(&[
            (0.0, 0, "particles/particles_00000.vtp".into()),
            (0.0, 1, "particles/walls_00000.vtp".into()),
        ]);
        assert!(s.contains("part=\"0\" file=\"particles/particles_00000.vtp\""));
        assert!(s.contains("part=\"1\" file=\"particles/walls_00000.vtp\""));
    }
}
