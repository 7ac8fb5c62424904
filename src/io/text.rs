//! Text attributes as FIXED-length strings (the exact length of the text).
//!
//! Variable-length strings live in HDF5's global heap, and a damaged global
//! heap makes HDF5 1.10.8 loop forever while reading one (`H5HG_read`,
//! found by tests/io/files.rs's byte scans: one flipped byte of the heap's
//! collection hung `dropmpi verify` and `--restart`). A fixed-length string
//! sits in the object header with the attribute, whose damage HDF5 reports.
//! Older files with variable-length strings are still read.

use hdf5::types::VarLenUnicode;
use hdf5_sys::h5a::{H5Aclose, H5Acreate2, H5Aget_space, H5Aget_type, H5Aread, H5Awrite};
use hdf5_sys::h5i::hid_t;
use hdf5_sys::h5p::H5P_DEFAULT;
use hdf5_sys::h5s::{H5S_class_t, H5Sclose, H5Screate, H5Sget_simple_extent_npoints};
use hdf5_sys::h5t::{
    H5T_class_t, H5T_cset_t, H5T_str_t, H5Tclose, H5Tcopy, H5Tget_class, H5Tget_size, H5Tis_variable_str, H5Tset_cset,
    H5Tset_size, H5Tset_strpad, H5T_C_S1,
};
use std::path::Path;

/// The longest text attribute read back (a damaged header may claim more).
const MAX_TEXT: usize = 1 << 24;

/// Write `text` as a scalar fixed-length UTF-8 string attribute of `loc`
/// (collective under MPI, like every attribute write: same text everywhere).
pub(crate) fn write(loc: &hdf5::Location, name: &str, text: &str) -> hdf5::Result<()> {
    let cname = std::ffi::CString::new(name).map_err(|_| hdf5::Error::from("attribute name with a NUL"))?;
    hdf5::sync::sync(|| {
        // SAFETY: every id is created here and closed before returning; the
        // buffer holds max(len, 1) bytes, the size of the string type.
        unsafe {
            let bytes = text.as_bytes();
            let padded: Vec<u8> = if bytes.is_empty() { vec![0] } else { bytes.to_vec() };
            let dtype = H5Tcopy(*H5T_C_S1);
            if dtype < 0 {
                return Err(hdf5::Error::from("cannot copy the string type"));
            }
            let space = H5Screate(H5S_class_t::H5S_SCALAR);
            let mut attr: hid_t = -1;
            let ok = H5Tset_size(dtype, padded.len()) >= 0
                && H5Tset_strpad(dtype, H5T_str_t::H5T_STR_NULLPAD) >= 0
                && H5Tset_cset(dtype, H5T_cset_t::H5T_CSET_UTF8) >= 0
                && space >= 0
                && {
                    attr = H5Acreate2(loc.id(), cname.as_ptr(), dtype, space, H5P_DEFAULT, H5P_DEFAULT);
                    attr >= 0
                }
                && H5Awrite(attr, dtype, padded.as_ptr().cast()) >= 0;
            if attr >= 0 {
                H5Aclose(attr);
            }
            if space >= 0 {
                H5Sclose(space);
            }
            H5Tclose(dtype);
            if ok {
                Ok(())
            } else {
                Err(hdf5::Error::from(format!("cannot write the text attribute '{name}'")))
            }
        }
    })
}

/// Read a scalar string attribute (fixed length, or variable length from
/// an older file). Invalid UTF-8 (a damaged file) is replaced, not trusted.
pub(crate) fn read(loc: &hdf5::Location, path: &Path, name: &str) -> Result<String, String> {
    let here = path.display();
    let attr = loc.attr(name).map_err(|e| format!("{here}: attribute '{name}': {e}"))?;
    let fixed = hdf5::sync::sync(|| {
        // SAFETY: the ids are from a live attribute and closed here; the
        // buffer holds exactly the type's size, checked against MAX_TEXT.
        unsafe {
            let dtype = H5Aget_type(attr.id());
            if dtype < 0 {
                return Err(format!("{here}: attribute '{name}': unreadable type"));
            }
            let space = H5Aget_space(attr.id());
            let points = if space >= 0 {
                H5Sget_simple_extent_npoints(space)
            } else {
                -1
            };
            if space >= 0 {
                H5Sclose(space);
            }
            let result = if H5Tget_class(dtype) != H5T_class_t::H5T_STRING || points != 1 {
                Err(format!("{here}: attribute '{name}' is not one text"))
            } else if H5Tis_variable_str(dtype) > 0 {
                Ok(None)
            } else {
                let size = H5Tget_size(dtype);
                if size == 0 || size > MAX_TEXT {
                    Err(format!("{here}: attribute '{name}' claims a text of {size} bytes"))
                } else {
                    let mut buf = vec![0u8; size];
                    if H5Aread(attr.id(), dtype, buf.as_mut_ptr().cast()) < 0 {
                        Err(format!("{here}: attribute '{name}' cannot be read"))
                    } else {
                        let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
                        Ok(Some(String::from_utf8_lossy(&buf[..end]).into_owned()))
                    }
                }
            };
            H5Tclose(dtype);
            result
        }
    })?;
    match fixed {
        Some(text) => Ok(text),
        None => attr
            .read_scalar::<VarLenUnicode>()
            .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned())
            .map_err(|e| format!("{here}: attribute '{name}': {e}")),
    }
}
