//! A Zarr array's metadata (`.zarray` for v2, `zarr.json` for v3), read as JSON and checked
//! before `zarrs` is handed it: the shape, the chunk (and shard) shapes and the data type
//! must be ones voxcast can read without an absurd allocation.

use serde_json::Value;
use voxcast::VoxelType;

/// The largest chunk (or inner chunk of a shard) voxcast decodes: 2^28 voxels (256 Mi; a
/// 645³ chunk). Larger ones are refused before anything is read.
pub const MAX_CHUNK_VOXELS: u64 = 1 << 28;

/// The most inner chunks one shard may index (its index takes 16 bytes each).
pub const MAX_CHUNKS_PER_SHARD: u64 = 1 << 24;

/// The largest axis of a store: 2^31 grid points (far beyond any volume, but well inside
/// every index type on the way).
pub const MAX_AXIS: u64 = 1 << 31;

/// The largest metadata document read (a `.zarray`, `.zattrs` or `zarr.json`).
pub const MAX_METADATA_BYTES: u64 = 16 << 20;

/// What voxcast needs to know of an array before reading it.
#[derive(Clone, Debug, PartialEq)]
pub struct ArrayInfo {
    /// Zarr format, 2 or 3.
    pub zarr_format: u8,
    /// The shape, in array order (slowest first).
    pub shape: Vec<u64>,
    /// The storage chunk (v3: the shard when sharded), array order.
    pub chunk: Vec<u64>,
    /// The inner chunk of a shard, array order (the chunk itself when not sharded).
    pub inner_chunk: Vec<u64>,
    /// The voxel type.
    pub voxel_type: VoxelType,
    /// A short description of the codecs ("blosc/lz4", "sharded zstd", "gzip", "none").
    pub codecs: String,
    /// The JSON document, for `zarrs`.
    pub document: Value,
}

/// Parses and checks an array's metadata document; errors name the key at fault.
pub fn parse_array(doc: &Value) -> Result<ArrayInfo, String> {
    let format = doc
        .get("zarr_format")
        .and_then(Value::as_u64)
        .ok_or("zarr_format: missing or not a number")?;
    let shape = dims(doc.get("shape"), "shape")?;
    let info = match format {
        2 => {
            let chunk = dims(doc.get("chunks"), "chunks")?;
            let dtype = doc
                .get("dtype")
                .and_then(Value::as_str)
                .ok_or("dtype: missing or not a string (structured dtypes are not voxels)")?;
            let voxel_type = v2_dtype(dtype)?;
            let codecs = match doc.get("compressor") {
                None | Some(Value::Null) => "none".to_string(),
                Some(c) => {
                    let id = c.get("id").and_then(Value::as_str).unwrap_or("?");
                    match c.get("cname").and_then(Value::as_str) {
                        Some(cname) => format!("{id}/{cname}"),
                        None => id.to_string(),
                    }
                }
            };
            ArrayInfo {
                zarr_format: 2,
                inner_chunk: chunk.clone(),
                chunk,
                shape,
                voxel_type,
                codecs,
                document: doc.clone(),
            }
        }
        3 => {
            if doc.get("node_type").and_then(Value::as_str) != Some("array") {
                return Err("node_type: not 'array'".into());
            }
            let grid = doc.get("chunk_grid").ok_or("chunk_grid: missing")?;
            if grid.get("name").and_then(Value::as_str) != Some("regular") {
                return Err("chunk_grid: only the 'regular' chunk grid is supported".into());
            }
            let chunk = dims(
                grid.get("configuration").and_then(|c| c.get("chunk_shape")),
                "chunk_grid.configuration.chunk_shape",
            )?;
            let dtype = doc
                .get("data_type")
                .and_then(Value::as_str)
                .ok_or("data_type: missing or not a string")?;
            let voxel_type = VoxelType::from_numpy_name(dtype)
                .ok_or_else(|| format!("data_type: '{dtype}' is not a voxel type voxcast reads (uint8/16/32, int8/16/32, float32/64)"))?;
            let codecs = doc
                .get("codecs")
                .and_then(Value::as_array)
                .ok_or("codecs: missing or not a list")?;
            let (inner_chunk, codecs) = match codecs
                .iter()
                .find(|c| c.get("name").and_then(Value::as_str) == Some("sharding_indexed"))
            {
                Some(sharding) => {
                    let conf = sharding.get("configuration");
                    let inner = dims(
                        conf.and_then(|c| c.get("chunk_shape")),
                        "codecs.sharding_indexed.chunk_shape",
                    )?;
                    if inner.len() != chunk.len()
                        || inner.iter().zip(&chunk).any(|(i, s)| s % i != 0)
                    {
                        return Err(format!(
                            "codecs.sharding_indexed.chunk_shape: {inner:?} does not divide the shard {chunk:?}"
                        ));
                    }
                    let per_shard: u64 = chunk.iter().zip(&inner).map(|(s, i)| s / i).product();
                    if per_shard > MAX_CHUNKS_PER_SHARD {
                        return Err(format!(
                            "codecs.sharding_indexed: {per_shard} inner chunks per shard (at most {MAX_CHUNKS_PER_SHARD})"
                        ));
                    }
                    let names = conf
                        .and_then(|c| c.get("codecs"))
                        .map(codec_names)
                        .unwrap_or_default();
                    (inner, format!("sharded {names}"))
                }
                None => (chunk.clone(), codec_names(&Value::Array(codecs.clone()))),
            };
            ArrayInfo {
                zarr_format: 3,
                shape,
                chunk,
                inner_chunk,
                voxel_type,
                codecs,
                document: doc.clone(),
            }
        }
        n => return Err(format!("zarr_format: {n} (voxcast reads 2 and 3)")),
    };
    if info.chunk.len() != info.shape.len() {
        return Err(format!(
            "chunks: {} dimensions for a {}-dimensional shape",
            info.chunk.len(),
            info.shape.len()
        ));
    }
    let inner: u64 = info
        .inner_chunk
        .iter()
        .try_fold(1u64, |a, &c| a.checked_mul(c))
        .unwrap_or(u64::MAX);
    if inner > MAX_CHUNK_VOXELS {
        return Err(format!(
            "chunks: {:?} is {inner} voxels a chunk (at most {MAX_CHUNK_VOXELS})",
            info.inner_chunk
        ));
    }
    Ok(info)
}

/// The non-empty codec names of a v3 codec list, `bytes` left out ("zstd", "blosc/lz4").
fn codec_names(codecs: &Value) -> String {
    let names: Vec<String> = codecs
        .as_array()
        .map(|l| {
            l.iter()
                .filter_map(|c| {
                    let name = c.get("name").and_then(Value::as_str)?;
                    (name != "bytes").then(|| {
                        match c
                            .get("configuration")
                            .and_then(|c| c.get("cname"))
                            .and_then(Value::as_str)
                        {
                            Some(cname) => format!("{name}/{cname}"),
                            None => name.to_string(),
                        }
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    if names.is_empty() {
        "none".into()
    } else {
        names.join("+")
    }
}

/// A list of positive sizes (1 to 8 of them, each at most [`MAX_AXIS`]).
fn dims(v: Option<&Value>, key: &str) -> Result<Vec<u64>, String> {
    let list = v
        .and_then(Value::as_array)
        .ok_or_else(|| format!("{key}: missing or not a list"))?;
    if list.is_empty() || list.len() > 8 {
        return Err(format!("{key}: {} dimensions (1 to 8)", list.len()));
    }
    list.iter()
        .map(|x| match x.as_u64() {
            Some(n) if (1..=MAX_AXIS).contains(&n) => Ok(n),
            _ => Err(format!(
                "{key}: {x} is not a size from 1 to {MAX_AXIS} (absurd or broken)"
            )),
        })
        .collect()
}

/// A v2 numpy dtype string ("<u2", "|u1", ">f4") as a voxel type (byte order is zarrs's job).
fn v2_dtype(d: &str) -> Result<VoxelType, String> {
    let body = d.trim_start_matches(['<', '>', '|', '=']);
    let t = match body {
        "u1" => VoxelType::U8,
        "i1" => VoxelType::I8,
        "u2" => VoxelType::U16,
        "i2" => VoxelType::I16,
        "u4" => VoxelType::U32,
        "i4" => VoxelType::I32,
        "f4" => VoxelType::F32,
        "f8" => VoxelType::F64,
        _ => {
            return Err(format!(
                "dtype: '{d}' is not a voxel type voxcast reads (u1/u2/u4, i1/i2/i4, f4/f8)"
            ))
        }
    };
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn reads_v2_and_sharded_v3() {
        let v2 = json!({"zarr_format": 2, "shape": [13, 17, 20], "chunks": [8, 8, 8],
            "dtype": "<u2", "compressor": {"id": "blosc", "cname": "lz4"}, "fill_value": 0,
            "order": "C", "filters": null});
        let a = parse_array(&v2).unwrap();
        assert_eq!(
            (a.voxel_type, a.codecs.as_str()),
            (VoxelType::U16, "blosc/lz4")
        );
        let v3 = json!({"zarr_format": 3, "node_type": "array", "shape": [1, 18, 21, 24],
            "data_type": "int16", "chunk_grid": {"name": "regular",
            "configuration": {"chunk_shape": [1, 16, 16, 16]}}, "fill_value": -1,
            "codecs": [{"name": "sharding_indexed", "configuration": {
                "chunk_shape": [1, 8, 8, 8], "codecs": [{"name": "bytes"}, {"name": "zstd"}]}}]});
        let a = parse_array(&v3).unwrap();
        assert_eq!(a.inner_chunk, vec![1, 8, 8, 8]);
        assert_eq!(a.codecs, "sharded zstd");
    }

    #[test]
    fn refuses_absurd_metadata() {
        let base = json!({"zarr_format": 2, "shape": [4, 4, 4], "chunks": [2, 2, 2],
            "dtype": "<u2", "compressor": null, "fill_value": 0});
        let with = |k: &str, v: Value| {
            let mut d = base.clone();
            d[k] = v;
            d
        };
        let cases = [
            (with("shape", json!([4, -1, 4])), "not a size"),
            (with("shape", json!([0, 4, 4])), "not a size"),
            (
                with("chunks", json!([100000, 100000, 100000])),
                "voxels a chunk",
            ),
            (with("chunks", json!([2, 2])), "dimensions for a"),
            (with("dtype", json!("<c16")), "not a voxel type"),
            (with("dtype", json!([["a", "<u2"]])), "structured"),
            (with("zarr_format", json!(4)), "reads 2 and 3"),
        ];
        for (doc, want) in cases {
            let e = parse_array(&doc).expect_err(&doc.to_string());
            assert!(e.contains(want), "{e} (want {want})");
        }
        let shard = json!({"zarr_format": 3, "node_type": "array", "shape": [1 << 30],
            "data_type": "uint8", "chunk_grid": {"name": "regular",
            "configuration": {"chunk_shape": [1 << 30]}},
            "codecs": [{"name": "sharding_indexed", "configuration": {"chunk_shape": [1]}}]});
        assert!(parse_array(&shard)
            .unwrap_err()
            .contains("inner chunks per shard"));
    }
}
