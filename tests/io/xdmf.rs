//! The XDMF sidecars open in ParaView only if every DataItem names a dataset
//! that exists with the stated shape and number type: parse them and check.

use std::path::Path;

use crate::support::{self, run_expecting, scene, snapshot_names};

/// (dimensions, number type, precision, file, dataset) of every DataItem.
fn data_items(xml: &str) -> Vec<(Vec<usize>, String, usize, String, String)> {
    let attr = |tag: &str, name: &str| -> String {
        let key = format!("{name}=\"");
        let start = tag.find(&key).unwrap_or_else(|| panic!("{name} missing in {tag}")) + key.len();
        tag[start..start + tag[start..].find('"').unwrap()].to_string()
    };
    xml.split("<DataItem ")
        .skip(1)
        .map(|rest| {
            let (tag, body) = rest.split_once('>').unwrap();
            let text = &body[..body.find("</DataItem>").unwrap()];
            let (file, dataset) = text.trim().split_once(':').unwrap();
            assert_eq!(attr(tag, "Format"), "HDF");
            (
                attr(tag, "Dimensions").split(' ').map(|d| d.parse().unwrap()).collect(),
                attr(tag, "NumberType"),
                attr(tag, "Precision").parse().unwrap(),
                file.to_string(),
                dataset.to_string(),
            )
        })
        .collect()
}

fn check_item(dir: &Path, dims: &[usize], number: &str, precision: usize, file: &str, dataset: &str) {
    let h5 = hdf5::File::open(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    let ds = h5.dataset(dataset).unwrap_or_else(|e| panic!("{file}:{dataset}: {e}"));
    assert_eq!(ds.shape(), dims, "{file}:{dataset} shape");
    let dtype = ds.dtype().unwrap();
    assert_eq!(dtype.size(), precision, "{file}:{dataset} bytes");
    let class = dtype.to_descriptor().unwrap();
    use hdf5::types::{IntSize, TypeDescriptor as T};
    let expected = match (number, precision) {
        ("Float", 8) => T::Float(hdf5::types::FloatSize::U8),
        ("UInt", 8) => T::Unsigned(IntSize::U8),
        ("UChar", 1) => T::Unsigned(IntSize::U1),
        ("Int", 4) => T::Integer(IntSize::U4),
        other => panic!("{file}:{dataset}: unexpected XDMF type {other:?}"),
    };
    assert_eq!(class, expected, "{file}:{dataset} type");
}

#[test]
fn every_dataset_the_xdmf_names_exists_with_its_shape_and_type() {
    let small_3d = [
        "drop.0.diameter=10.0",
        "relax.steps=50",
        "wall.x=[-10.0,10.0]",
        "wall.z=[-10.0,10.0]",
        "run.end_time=0.5",
        "output.snapshot_every=20",
    ];
    let cases: [(&str, &str, &[&str]); 2] = [
        ("2d", "formation.toml", &["run.steps=200", "output.snapshot_every=100"]),
        ("3d", "impact3d.toml", &small_3d),
    ];
    for (name, file, sets) in cases {
        let out = support::scratch("xdmf", name).join("out");
        run_expecting(2, &scene(file), sets, &out, &[], 0);
        let snaps = out.join("snapshots");
        let h5: Vec<String> = snapshot_names(&out)
            .into_iter()
            .filter(|n| n.ends_with(".h5"))
            .collect();
        assert!(h5.len() >= 2, "{name}: {h5:?}");
        let series = std::fs::read_to_string(snaps.join("snapshots.xmf")).expect("snapshots.xmf");
        assert!(series.contains("CollectionType=\"Temporal\""));
        assert_eq!(
            series.matches("<Grid Name=\"step").count(),
            h5.len(),
            "{name}: one grid per snapshot"
        );
        let items = data_items(&series);
        assert_eq!(items.len(), 9 * h5.len(), "{name}: nine datasets per snapshot");
        for (dims, number, precision, file, dataset) in &items {
            check_item(&snaps, dims, number, *precision, file, dataset);
        }
        for h in &h5 {
            let sidecar =
                std::fs::read_to_string(snaps.join(h.replace(".h5", ".xmf"))).expect("a sidecar per snapshot");
            assert_eq!(data_items(&sidecar).len(), 9);
            assert!(sidecar.contains(&format!(">{h}:/particles/position<")));
        }
    }
}
