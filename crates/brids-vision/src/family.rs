//! The tag36h11 family's code words and bit layout, read from the detector library
//! itself (libapriltag's `apriltag_family_t`), so the synthetic camera draws exactly
//! the tags the detector decodes, with no table copied into brids.
//!
//! This is the one module of brids-vision that uses `unsafe`: the `apriltag` crate
//! exposes a family only as a raw pointer, and reading its fields is a raw read.
//! Everything here is copied out into owned vectors at once, and the family is
//! destroyed by its own `Drop`.

use crate::VisionError;

/// A tag family's layout and codes, owned.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TagFamily {
    /// The family's name, e.g. `tag36h11`.
    pub name: String,
    /// Code words, one per tag id (bit `nbits - 1 - i` is data bit `i`).
    pub codes: Vec<u64>,
    /// Data bit positions in cells, x (columns), counted from the black border's
    /// outer corner (can be negative for families with data outside the border).
    pub bit_x: Vec<i32>,
    /// Data bit positions in cells, y (rows).
    pub bit_y: Vec<i32>,
    /// The black border's width in cells (tag36h11: 8).
    pub width_at_border: u32,
    /// The whole tag's width in cells, including the white ring (tag36h11: 10).
    pub total_width: u32,
    /// Border white on black (only some families).
    pub reversed_border: bool,
}

impl TagFamily {
    /// tag36h11 as the linked libapriltag defines it.
    pub fn tag36h11() -> Result<TagFamily, VisionError> {
        let family = apriltag::families::Tag36h11::default();
        let raw = apriltag::families::ApriltagFamily::into_raw(family);
        let copied = read_family(raw);
        // SAFETY: `raw` came from `tag36h11_create` via `into_raw`, which gives up
        // ownership; it is destroyed exactly once, here, after the fields were copied.
        #[allow(unsafe_code)]
        unsafe {
            apriltag_sys::tag36h11_destroy(raw);
        }
        copied
    }

    /// Cell colours of tag `id`, row-major, `total_width²` cells, `true` = white.
    pub fn cells(&self, id: u32) -> Result<Vec<bool>, VisionError> {
        let code = *self.codes.get(id as usize).ok_or(VisionError::UnknownTag {
            id,
            family: self.name.clone(),
            count: self.codes.len(),
        })?;
        let w = self.total_width as i32;
        let border_start = (w - self.width_at_border as i32) / 2;
        let mut cells = vec![true; (w * w) as usize];
        for y in 0..w {
            for x in 0..w {
                let in_border = x >= border_start
                    && x < border_start + self.width_at_border as i32
                    && y >= border_start
                    && y < border_start + self.width_at_border as i32;
                let white = if self.reversed_border {
                    in_border
                } else {
                    !in_border
                };
                cells[(y * w + x) as usize] = white;
            }
        }
        let nbits = self.bit_x.len();
        for i in 0..nbits {
            let bit = (code >> (nbits - 1 - i)) & 1 == 1;
            let (x, y) = (self.bit_x[i] + border_start, self.bit_y[i] + border_start);
            if (0..w).contains(&x) && (0..w).contains(&y) {
                cells[(y * w + x) as usize] = bit;
            }
        }
        Ok(cells)
    }
}

/// Copies a family's fields out of the library's struct.
fn read_family(raw: *mut apriltag_sys::apriltag_family_t) -> Result<TagFamily, VisionError> {
    if raw.is_null() {
        return Err(VisionError::Detector(
            "tag36h11_create returned null".into(),
        ));
    }
    // SAFETY: `raw` is a live family from `tag36h11_create`; libapriltag fills
    // `codes` with `ncodes` words and `bit_x`/`bit_y` with `nbits` entries each, and
    // `name` with a NUL-terminated string. We only read, and copy everything out.
    #[allow(unsafe_code)]
    let family = unsafe {
        let f = &*raw;
        let codes = std::slice::from_raw_parts(f.codes, f.ncodes as usize).to_vec();
        let bit_x = std::slice::from_raw_parts(f.bit_x, f.nbits as usize);
        let bit_y = std::slice::from_raw_parts(f.bit_y, f.nbits as usize);
        let name = std::ffi::CStr::from_ptr(f.name)
            .to_string_lossy()
            .into_owned();
        TagFamily {
            name,
            codes,
            bit_x: bit_x.iter().map(|&v| v as i32).collect(),
            bit_y: bit_y.iter().map(|&v| v as i32).collect(),
            width_at_border: f.width_at_border as u32,
            total_width: f.total_width as u32,
            reversed_border: f.reversed_border,
        }
    };
    Ok(family)
}
