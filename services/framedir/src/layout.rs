//! Where things live in a frame directory.

use std::path::{Path, PathBuf};

pub(crate) const CAMERA_FILE: &str = "camera.json";
pub(crate) const RGB_DIR: &str = "rgb";
pub(crate) const DEPTH_DIR: &str = "depth";
pub(crate) const GT_DIR: &str = "gt";

pub(crate) fn camera_path(dir: &Path) -> PathBuf {
    dir.join(CAMERA_FILE)
}

pub(crate) fn rgb_path(dir: &Path, index: usize) -> PathBuf {
    dir.join(RGB_DIR).join(file_name(index, "png"))
}

pub(crate) fn depth_path(dir: &Path, index: usize) -> PathBuf {
    dir.join(DEPTH_DIR).join(file_name(index, "png"))
}

pub(crate) fn gt_path(dir: &Path, index: usize) -> PathBuf {
    dir.join(GT_DIR).join(file_name(index, "json"))
}

fn file_name(index: usize, extension: &str) -> String {
    format!("{index:06}.{extension}")
}

/// The index of a frame file called `name`, if it is one.
///
/// Only the canonical spelling counts, so that `0000001.png` and `000001.png` cannot both
/// claim frame 1.
pub(crate) fn parse_file_name(name: &str, extension: &str) -> Option<usize> {
    let stem = name.strip_suffix(extension)?.strip_suffix('.')?;
    if stem.len() < 6 || !stem.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let index: usize = stem.parse().ok()?;
    (stem.len() == 6 || !stem.starts_with('0')).then_some(index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_only_canonical_ones_parse() {
        assert_eq!(file_name(7, "png"), "000007.png");
        assert_eq!(file_name(1_234_567, "png"), "1234567.png");
        assert_eq!(parse_file_name("000007.png", "png"), Some(7));
        assert_eq!(parse_file_name("000000.png", "png"), Some(0));
        assert_eq!(parse_file_name("1234567.png", "png"), Some(1_234_567));
        for bad in [
            "0000007.png",
            "00007.png",
            "000007.PNG",
            "000007.png.tmp",
            "+00007.png",
            "00000a.png",
            "000007png",
            ".png",
            "99999999999999999999999.png",
        ] {
            assert_eq!(parse_file_name(bad, "png"), None, "{bad}");
        }
    }
}
