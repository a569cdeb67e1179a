//! Datasets with ground truth: a Middlebury 2014 stereo folder, and a folder of labelled images.

use crate::error::require;
use crate::pfm::{read_pfm, PfmChannels, PfmImage};
use crate::{EvalError, Result};
use cogstereo::geometry::{read_middlebury, StereoRig};
use cogstereo::matching::DEFAULT_MAX_DISPARITY;
use cogstereo::{ColorImage, Rect};
use std::path::{Path, PathBuf};

/// Left image of a Middlebury 2014 folder.
pub const LEFT_IMAGE: &str = "im0.png";
/// Right image of a Middlebury 2014 folder.
pub const RIGHT_IMAGE: &str = "im1.png";
/// Ground-truth disparity of the left image.
pub const GROUND_TRUTH: &str = "disp0.pfm";
/// Calibration, with ndisp.
pub const CALIBRATION: &str = "calib.txt";
/// The pixel value of a ground-truth PNG that means "unknown".
pub const UNKNOWN_PNG_VALUE: u16 = 0;
pub use cogstereo::image::{image_files, IMAGE_EXTENSIONS};

/// A dense disparity map of the left image; `None` where there is no ground truth.
///
/// Unknown pixels are stored as `inf`, the convention of Middlebury's PFM files.
#[derive(Debug, Clone, PartialEq)]
pub struct DisparityMap {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl DisparityMap {
    /// The exact ground truth of a synthetic scene ([`cogstereo::synthetic`]), its occluded
    /// pixels (that the right camera does not see) unknown, as in Middlebury.
    pub fn of_scene(scene: &cogstereo::synthetic::Scene) -> Result<Self> {
        let gt = scene
            .disparity
            .iter()
            .zip(&scene.occluded)
            .map(|(&d, &hidden)| if hidden { f32::INFINITY } else { d })
            .collect();
        Self::new(scene.left.width(), scene.left.height(), gt)
    }

    /// Wraps `width * height` values, row-major; non-finite values mean "no ground truth".
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        if width == 0 || height == 0 || data.len() != width * height {
            return Err(EvalError::InvalidParameter {
                name: "disparity map",
                reason: format!("{} values for a {width}x{height} map", data.len()),
            });
        }
        let data = data
            .into_iter()
            .map(|v| if v.is_finite() { v } else { f32::INFINITY })
            .collect();
        Ok(Self { width, height, data })
    }

    /// A one-channel PFM image as a disparity map (`inf` = unknown).
    pub fn from_pfm(img: PfmImage, path: &Path) -> Result<Self> {
        if img.channels != PfmChannels::Grey {
            return Err(EvalError::Pfm {
                path: path.to_path_buf(),
                reason: "a disparity map must have one channel ('Pf'), found three ('PF')".into(),
            });
        }
        Self::new(img.width, img.height, img.data)
    }

    /// Reads a PFM ground truth.
    pub fn read_pfm(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_pfm(read_pfm(path)?, path)
    }

    /// Reads a ground-truth PNG (8 or 16 bit) where disparity = value / `scale` and 0 means
    /// unknown, as Middlebury 2006 (scale 1 or 4 etc.) and KITTI (scale 256) ship it.
    pub fn read_png(path: impl AsRef<Path>, scale: f64) -> Result<Self> {
        let path = path.as_ref();
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(EvalError::InvalidParameter {
                name: "--gt-scale",
                reason: format!("{scale} must be a positive number (disparity = pixel value / scale)"),
            });
        }
        require(path, "ground-truth PNG")?;
        // The pipeline's reader, so that the pixel limit holds here too.
        let img = cogstereo::image::open_stored(path).map_err(|e| EvalError::GroundTruth {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let (w, h) = (img.width() as usize, img.height() as usize);
        // Keep the stored values: 16-bit files as they are, 8-bit ones without to_luma16's stretch.
        let color = img.color();
        let stored: Vec<u16> = if color.bytes_per_pixel() / color.channel_count() >= 2 {
            img.to_luma16().into_raw()
        } else {
            img.to_luma8().into_raw().into_iter().map(u16::from).collect()
        };
        let data = stored
            .into_iter()
            .map(|v| {
                if v == UNKNOWN_PNG_VALUE {
                    f32::INFINITY
                } else {
                    (f64::from(v) / scale) as f32
                }
            })
            .collect();
        Self::new(w, h, data)
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The disparity at (x, y), `None` where unknown or outside.
    pub fn get(&self, x: usize, y: usize) -> Option<f64> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let v = self.data[y * self.width + x];
        v.is_finite().then_some(f64::from(v))
    }

    /// The known disparities inside `rect` (clipped to the map), row by row.
    pub fn valid_in(&self, rect: Rect) -> Vec<f64> {
        let (x1, y1) = (rect.right().min(self.width), rect.bottom().min(self.height));
        (rect.y..y1)
            .flat_map(|y| (rect.x..x1).filter_map(move |x| self.get(x, y)))
            .collect()
    }

    /// The map as a one-channel PFM image (`inf` where unknown).
    pub fn to_pfm(&self) -> PfmImage {
        PfmImage {
            width: self.width,
            height: self.height,
            channels: PfmChannels::Grey,
            data: self.data.clone(),
        }
    }
}

/// Where the ground truth of a stereo dataset comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum GroundTruthSource {
    /// `disp0.pfm` in the dataset folder.
    MiddleburyPfm,
    /// A PNG with disparity = value / scale, 0 = unknown.
    Png { path: PathBuf, scale: f64 },
}

/// A rectified stereo pair with the ground truth of its left image.
#[derive(Debug, Clone)]
pub struct StereoDataset {
    /// The folder it was read from.
    pub root: PathBuf,
    pub left: ColorImage,
    pub right: ColorImage,
    pub ground_truth: DisparityMap,
    /// The calibration, when `calib.txt` exists.
    pub rig: Option<StereoRig>,
}

impl StereoDataset {
    /// Reads a Middlebury 2014 folder (`im0.png`, `im1.png`, `disp0.pfm`, optional `calib.txt`),
    /// or its images with another ground truth. Every file is checked to exist and to match the
    /// left image's size.
    pub fn open(root: impl AsRef<Path>, gt: &GroundTruthSource) -> Result<Self> {
        let root = root.as_ref().to_path_buf();
        if !root.is_dir() {
            return Err(EvalError::MissingFile {
                path: root,
                what: "dataset folder",
            });
        }
        let left = ColorImage::open(require(root.join(LEFT_IMAGE), "left image")?)?;
        let right = ColorImage::open(require(root.join(RIGHT_IMAGE), "right image")?)?;
        left.check_same_size(&right)?;
        let (gt_path, ground_truth) = match gt {
            GroundTruthSource::MiddleburyPfm => {
                let p = require(root.join(GROUND_TRUTH), "ground truth")?;
                let m = DisparityMap::read_pfm(&p)?;
                (p, m)
            }
            GroundTruthSource::Png { path, scale } => (path.clone(), DisparityMap::read_png(path, *scale)?),
        };
        if ground_truth.width() != left.width() || ground_truth.height() != left.height() {
            return Err(EvalError::GroundTruthSize {
                path: gt_path,
                width: left.width(),
                height: left.height(),
                found_width: ground_truth.width(),
                found_height: ground_truth.height(),
            });
        }
        let calib = root.join(CALIBRATION);
        let rig = if calib.exists() {
            Some(read_middlebury(&calib)?)
        } else {
            None
        };
        Ok(Self {
            root,
            left,
            right,
            ground_truth,
            rig,
        })
    }

    /// The disparity range: the caller's, else the calibration's ndisp, else the core's default.
    pub fn max_disparity(&self, requested: Option<usize>) -> usize {
        requested
            .or_else(|| self.rig.as_ref().and_then(|r| r.ndisp))
            .unwrap_or(DEFAULT_MAX_DISPARITY)
    }

    /// The folder's name, for reports.
    pub fn name(&self) -> String {
        folder_name(&self.root)
    }
}

/// The last component of a path, for reports.
pub fn folder_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// The images of one label.
#[derive(Debug, Clone)]
pub struct LabelImages {
    pub label: String,
    pub images: Vec<ColorImage>,
}

/// A recognition dataset: one sub-folder of images per label.
#[derive(Debug, Clone)]
pub struct LabelledSet {
    pub root: PathBuf,
    /// Labels in name order, each with its images in file-name order.
    pub labels: Vec<LabelImages>,
}

/// Reads every image of a folder; a folder with none is an error.
pub fn read_images(dir: &Path) -> Result<Vec<ColorImage>> {
    if !dir.is_dir() {
        return Err(EvalError::MissingFile {
            path: dir.to_path_buf(),
            what: "image folder",
        });
    }
    let files = image_files(dir)?;
    if files.is_empty() {
        return Err(EvalError::EmptyLabel {
            path: dir.to_path_buf(),
        });
    }
    files
        .iter()
        .map(|f| ColorImage::open(f).map_err(EvalError::from))
        .collect()
}

impl LabelledSet {
    /// Reads every label folder of `root`. A missing root, a root without sub-folders, or a label
    /// folder without images is an error naming the folder.
    pub fn open(root: impl AsRef<Path>) -> Result<Self> {
        let root = root.as_ref().to_path_buf();
        if !root.is_dir() {
            return Err(EvalError::MissingFile {
                path: root,
                what: "dataset folder",
            });
        }
        let entries = std::fs::read_dir(&root).map_err(|e| EvalError::Io {
            path: root.clone(),
            reason: e.to_string(),
        })?;
        let mut dirs: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        dirs.sort();
        if dirs.is_empty() {
            return Err(EvalError::NoLabels { path: root });
        }
        let labels = dirs
            .iter()
            .map(|d| {
                Ok(LabelImages {
                    label: folder_name(d),
                    images: read_images(d)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { root, labels })
    }

    /// The index of `label`, or an error listing the labels.
    pub fn label_index(&self, label: &str) -> Result<usize> {
        self.labels
            .iter()
            .position(|l| l.label == label)
            .ok_or_else(|| EvalError::UnknownLabel {
                label: label.to_string(),
                known: self
                    .labels
                    .iter()
                    .map(|l| l.label.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    pub fn name(&self) -> String {
        folder_name(&self.root)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pfm::write_pfm;
    use crate::testdata::write_tiny_middlebury;

    #[test]
    fn reads_a_middlebury_folder_and_names_missing_files() {
        let dir = tempfile::tempdir().unwrap();
        write_tiny_middlebury(dir.path(), 40, 12, 3);
        let ds = StereoDataset::open(dir.path(), &GroundTruthSource::MiddleburyPfm).unwrap();
        assert_eq!(ds.ground_truth.get(0, 0), None);
        assert_eq!(ds.ground_truth.get(5, 5), Some(3.0));
        assert_eq!(ds.ground_truth.valid_in(Rect::new(0, 0, 2, 2)), vec![3.0, 3.0]);
        assert_eq!(ds.max_disparity(None), DEFAULT_MAX_DISPARITY);
        assert_eq!(ds.max_disparity(Some(9)), 9);
        std::fs::remove_file(dir.path().join(GROUND_TRUTH)).unwrap();
        let err = StereoDataset::open(dir.path(), &GroundTruthSource::MiddleburyPfm)
            .unwrap_err()
            .to_string();
        assert!(err.contains("disp0.pfm"), "{err}");
    }

    #[test]
    fn ground_truth_of_the_wrong_size_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        write_tiny_middlebury(dir.path(), 40, 12, 3);
        write_pfm(
            dir.path().join(GROUND_TRUTH),
            &PfmImage::grey(4, 4, vec![1.0; 16]).unwrap(),
        )
        .unwrap();
        let err = StereoDataset::open(dir.path(), &GroundTruthSource::MiddleburyPfm).unwrap_err();
        assert!(
            matches!(err, EvalError::GroundTruthSize { found_width: 4, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("40x12"));
    }

    #[test]
    fn png_ground_truth_divides_by_the_scale_and_zero_is_unknown() {
        let dir = tempfile::tempdir().unwrap();
        let p8 = dir.path().join("gt8.png");
        image::GrayImage::from_raw(2, 1, vec![0, 12])
            .unwrap()
            .save(&p8)
            .unwrap();
        let m = DisparityMap::read_png(&p8, 4.0).unwrap();
        assert_eq!((m.get(0, 0), m.get(1, 0)), (None, Some(3.0)));
        let p16 = dir.path().join("gt16.png");
        image::ImageBuffer::<image::Luma<u16>, _>::from_raw(2, 1, vec![0u16, 2560])
            .unwrap()
            .save(&p16)
            .unwrap();
        let m = DisparityMap::read_png(&p16, 256.0).unwrap();
        assert_eq!(m.get(1, 0), Some(10.0));
        assert!(DisparityMap::read_png(&p16, 0.0).is_err());
    }

    #[test]
    fn labelled_folders_need_images() {
        let dir = tempfile::tempdir().unwrap();
        let err = LabelledSet::open(dir.path()).unwrap_err();
        assert!(matches!(err, EvalError::NoLabels { .. }));
        std::fs::create_dir(dir.path().join("cats")).unwrap();
        let err = LabelledSet::open(dir.path()).unwrap_err();
        assert!(
            matches!(err, EvalError::EmptyLabel { .. }) && err.to_string().contains("cats"),
            "{err}"
        );
        image::GrayImage::new(3, 3).save(dir.path().join("cats/a.png")).unwrap();
        let set = LabelledSet::open(dir.path()).unwrap();
        assert_eq!(set.labels[0].images.len(), 1);
        assert!(set.label_index("dogs").unwrap_err().to_string().contains("cats"));
    }
}
