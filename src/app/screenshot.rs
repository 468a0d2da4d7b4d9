//! Screenshots: a PNG as shown (exposure, tonemap) and the linear EXR
//! beside it, written atomically and never over an older one unless asked.

use super::AppError;
use crate::frame::{Frame, FrameError};
use std::path::{Path, PathBuf};

/// Writes `png` and the EXR beside it. Returns a line saying what was saved.
pub fn save(image: &Frame, png: &Path, exposure: f32, force: bool) -> Result<String, AppError> {
    let exr = png.with_extension("exr");
    if let Some(dir) = png.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| FrameError::Write {
            path: dir.to_owned(),
            source,
        })?;
    }
    image.write_exr(&exr, force)?;
    image.write_png(png, exposure, force)?;
    Ok(format!("saved {} and {}", png.display(), exr.display()))
}

/// The first free `DIR/<scene>-NNNN.png` (neither it nor its EXR exists).
pub fn next_free(dir: &Path, scene: &str) -> Result<PathBuf, AppError> {
    let stem: String = scene
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    (0..10_000)
        .map(|i| dir.join(format!("{stem}-{i:04}.png")))
        .find(|p| !p.exists() && !p.with_extension("exr").exists())
        .ok_or_else(|| AppError::Render(format!("'{}' is full", dir.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbered_names_skip_taken_ones_and_odd_characters() {
        let dir = std::env::temp_dir().join(format!("bounce-shots-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let first = next_free(&dir, "my scene/1").unwrap();
        assert_eq!(first, dir.join("my_scene_1-0000.png"));
        std::fs::write(first.with_extension("exr"), b"").unwrap();
        assert_eq!(
            next_free(&dir, "my scene/1").unwrap(),
            dir.join("my_scene_1-0001.png")
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
