//! NNEF tensor files (`.dat`): a 128-byte little-endian header (magic `4E EF`, version,
//! data length, rank, up to 8 extents, bits per item, item-type code and vendor), then the
//! items, packed.

use tract_core::internal::*;

const HEADER: usize = 128;
/// tract's vendor code ("TR") marks its own item types; plain NNEF types have 0.
const TRACT_VENDOR: u16 = ((b'T' as u16) << 8) | b'R' as u16;

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

fn u16_at(bytes: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([bytes[at], bytes[at + 1]])
}

/// The element type for an NNEF (vendor, item type, bits) triple.
fn datum_type(vendor: u16, item: u16, bits: u32) -> Option<DatumType> {
    Some(match (vendor, item, bits) {
        (0, 0, 16) => DatumType::F16,
        (0, 0, 32) => DatumType::F32,
        (0, 0, 64) => DatumType::F64,
        (0, 1 | 2, 8) => DatumType::U8,
        (0, 1 | 2, 16) => DatumType::U16,
        (0, 1 | 2, 32) => DatumType::U32,
        (0, 1 | 2, 64) => DatumType::U64,
        (0, 3 | 4, 8) => DatumType::I8,
        (0, 3 | 4, 16) => DatumType::I16,
        (0, 3 | 4, 32) => DatumType::I32,
        (0, 3 | 4, 64) => DatumType::I64,
        (0, 5, 1 | 8) => DatumType::Bool,
        _ => return None,
    })
}

/// Reads one tensor file's bytes, checking the header against the data length.
pub fn read(bytes: &[u8]) -> TractResult<Tensor> {
    ensure!(
        bytes.len() >= HEADER,
        "{} bytes, shorter than the 128-byte header",
        bytes.len()
    );
    ensure!(
        bytes[..2] == [0x4e, 0xef],
        "not an NNEF tensor (wrong magic number)"
    );
    let data_len = u32_at(bytes, 4) as usize;
    let rank = u32_at(bytes, 8) as usize;
    ensure!(rank <= 8, "rank {rank} (at most 8)");
    let shape: TVec<usize> = (0..rank)
        .map(|i| u32_at(bytes, 12 + 4 * i) as usize)
        .collect();
    let bits = u32_at(bytes, 44);
    let (item, vendor) = (u16_at(bytes, 48), u16_at(bytes, 50));
    let dt = datum_type(vendor, item, bits).with_context(|| {
        let whose = if vendor == TRACT_VENDOR { "tract's own" } else { "an" };
        format!("{whose} item type (vendor {vendor}, code {item}, {bits} bits) this reader does not take")
    })?;
    let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    let want = count.and_then(|n| n.checked_mul(dt.size_of()));
    ensure!(
        want == Some(data_len),
        "header says {data_len} data bytes, shape {shape:?} of {dt:?} needs {want:?}"
    );
    let data = &bytes[HEADER..];
    ensure!(
        data.len() == data_len,
        "{} data bytes after the header, the header says {data_len} (truncated?)",
        data.len()
    );
    // SAFETY: `data` holds exactly `shape`'s items of `dt`, as checked above; every bit
    // pattern is a valid value of these plain types (bool excepted, checked below).
    let tensor = unsafe { Tensor::from_raw_dt(dt, &shape, data)? };
    if dt == DatumType::Bool {
        ensure!(
            data.iter().all(|&b| b <= 1),
            "a boolean item other than 0 or 1"
        );
    }
    Ok(tensor)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(shape: &[u32], bits: u32, item: u16, data: &[u8]) -> Vec<u8> {
        let mut h = vec![0u8; HEADER];
        h[..4].copy_from_slice(&[0x4e, 0xef, 1, 0]);
        h[4..8].copy_from_slice(&(data.len() as u32).to_le_bytes());
        h[8..12].copy_from_slice(&(shape.len() as u32).to_le_bytes());
        for (i, d) in shape.iter().enumerate() {
            h[12 + 4 * i..16 + 4 * i].copy_from_slice(&d.to_le_bytes());
        }
        h[44..48].copy_from_slice(&bits.to_le_bytes());
        h[48..50].copy_from_slice(&item.to_le_bytes());
        h.extend_from_slice(data);
        h
    }

    #[test]
    fn reads_floats_and_refuses_a_cut_file() {
        let data: Vec<u8> = [1.5f32, -2.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let f = file(&[2, 1], 32, 0, &data);
        let t = read(&f).unwrap();
        assert_eq!(t, tensor2(&[[1.5f32], [-2.0]]));
        let e = read(&f[..f.len() - 1]).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        let e = read(&file(&[3], 32, 0, &data)).unwrap_err().to_string();
        assert!(e.contains("needs"), "{e}");
        assert!(read(&f[..20]).is_err());
        let e = read(&file(&[2], 32, 9, &data)).unwrap_err().to_string();
        assert!(e.contains("does not take"), "{e}");
    }
}
