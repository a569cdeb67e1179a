//! Boxes drawn with a labelling tool, read from the files such tools export:
//!
//! - **COCO** JSON: `images` (`id`, `file_name` relative to the JSON's folder, `width`, `height`),
//!   `categories` (`id`, `name`) and `annotations` (`image_id`, `category_id`, `bbox` `[x, y, w, h]`
//!   in pixels);
//! - **YOLO**: a folder of images with one `.txt` per image beside it (or in a `labels/` folder
//!   beside `images/`), a line `class cx cy w h` per box in shares of the image's size, and the
//!   class names in `classes.txt` or `obj.names` (one a line) or `data.yaml` (`names:` a list, or
//!   a map from index to name). An image without a `.txt` has no box;
//! - **Pascal VOC** XML: one file per image (or a folder of them), `filename`, `size` and one
//!   `object` (`name`, `bndbox` `xmin ymin xmax ymax`) per box; the box is columns `xmin..xmax`.
//!
//! Frames are numbered from 1 in the file's order (COCO's `images` array; YOLO's images and VOC's
//! files by name). Every box is checked when read: a file that does not parse, an image that is
//! missing, a box outside its image, an empty box or one under [`MIN_BOX_SIDE`] px, or a label
//! with no box each give one error naming the file and the entry.

use super::one_box::MIN_BOX_SIDE;
use crate::{Error, Rect, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// A box may pass the image's edge by this much (pixels) before it is refused: tools round.
pub const EDGE_TOLERANCE: f64 = 0.5;
/// The files YOLO exports name its classes in, in the order they are looked for.
pub const YOLO_CLASS_FILES: [&str; 3] = ["classes.txt", "obj.names", "data.yaml"];
/// The image files a YOLO folder is searched for.
const IMAGE_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// Which labelling tool's format a file is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Coco,
    Yolo,
    Voc,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Coco => "COCO",
            Format::Yolo => "YOLO",
            Format::Voc => "Pascal VOC",
        })
    }
}

/// One drawn box and its label.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LabelledBox {
    pub label: String,
    pub rect: Rect,
}

/// One image with every box drawn on it (none: a frame of background only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnnotatedImage {
    pub path: PathBuf,
    pub width: usize,
    pub height: usize,
    pub boxes: Vec<LabelledBox>,
}

/// An annotation file read and checked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Annotations {
    /// The file (or folder) read.
    pub source: PathBuf,
    pub format: Format,
    /// The frames, numbered from 1 in this order.
    pub images: Vec<AnnotatedImage>,
}

/// Frames `first..=last`, numbered from 1: `A-B`, or `A` for one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameRange {
    pub first: usize,
    pub last: usize,
}

impl FrameRange {
    pub fn contains(&self, frame: usize) -> bool {
        (self.first..=self.last).contains(&frame)
    }
}

impl fmt::Display for FrameRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}-{}", self.first, self.last)
    }
}

impl FromStr for FrameRange {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let bad = |reason: &str| Error::InvalidParameter {
            name: "frames",
            reason: format!("'{s}': {reason}"),
        };
        let number = |t: &str| {
            t.trim()
                .parse::<usize>()
                .map_err(|_| bad("expected A-B, frame numbers from 1"))
        };
        let (first, last) = match s.split_once('-') {
            Some((a, b)) => (number(a)?, number(b)?),
            None => (number(s)?, number(s)?),
        };
        if first == 0 || last < first {
            return Err(bad("frames are numbered from 1 and A must not exceed B"));
        }
        Ok(Self { first, last })
    }
}

impl Annotations {
    /// Reads an annotation file, its format told by its name: a `.json` file is COCO, a `.xml`
    /// file or a folder of them is Pascal VOC, a folder with a class-name file (or such a file
    /// itself) is YOLO.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let ext = extension(path);
        if path.is_file() {
            return match ext.as_str() {
                "json" => Self::read_coco(path),
                "xml" => Self::read_voc(path),
                _ if YOLO_CLASS_FILES.iter().any(|n| file_name(path) == *n) => {
                    Self::read_yolo(path.parent().unwrap_or(Path::new(".")))
                }
                _ => Err(whole(
                    path,
                    "not an annotation file: expected COCO .json, Pascal VOC .xml, or a YOLO folder",
                )),
            };
        }
        if path.is_dir() {
            if has_any(path, &["xml"]) && !YOLO_CLASS_FILES.iter().any(|n| path.join(n).is_file()) {
                return Self::read_voc(path);
            }
            return Self::read_yolo(path);
        }
        Err(whole(path, "no such file or folder"))
    }

    /// Reads a COCO JSON file.
    pub fn read_coco(path: &Path) -> Result<Self> {
        let text = read_text(path)?;
        let coco: Coco = serde_json::from_str(&text).map_err(|e| whole(path, &format!("not COCO JSON: {e}")))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let categories: BTreeMap<i64, &str> = coco.categories.iter().map(|c| (c.id, c.name.as_str())).collect();
        let mut images = Vec::with_capacity(coco.images.len());
        let mut index = BTreeMap::new();
        for im in &coco.images {
            let entry = format!("image {} ({})", im.id, im.file_name);
            let file = dir.join(&im.file_name);
            let (width, height) = image_size(path, &entry, &file, im.width.zip(im.height))?;
            if index.insert(im.id, images.len()).is_some() {
                return Err(at(path, &entry, "a second image with this id"));
            }
            images.push(AnnotatedImage {
                path: file,
                width,
                height,
                boxes: Vec::new(),
            });
        }
        for (n, a) in coco.annotations.iter().enumerate() {
            let entry = format!("annotation {} (image {})", a.id.unwrap_or(n as i64 + 1), a.image_id);
            let &i = index
                .get(&a.image_id)
                .ok_or_else(|| at(path, &entry, "names an image that is not in `images`"))?;
            let label = *categories.get(&a.category_id).ok_or_else(|| {
                at(
                    path,
                    &entry,
                    &format!("names category {} that is not in `categories`", a.category_id),
                )
            })?;
            let bbox = match a.bbox.as_deref() {
                None | Some([]) => return Err(at(path, &entry, &format!("label '{label}' has no box"))),
                Some(&[x, y, w, h]) => [x, y, w, h],
                Some(other) => {
                    return Err(at(
                        path,
                        &entry,
                        &format!("bbox has {} numbers, expected [x, y, w, h]", other.len()),
                    ))
                }
            };
            let img = &mut images[i];
            let rect = pixel_box(path, &entry, bbox, img.width, img.height)?;
            img.boxes.push(LabelledBox {
                label: label.to_string(),
                rect,
            });
        }
        Ok(Self {
            source: path.to_path_buf(),
            format: Format::Coco,
            images,
        })
    }

    /// Reads a YOLO folder: the images of `dir` (or `dir/images`), their `.txt` beside them (or in
    /// `dir/labels`), the class names from the first of [`YOLO_CLASS_FILES`] in `dir`.
    pub fn read_yolo(dir: &Path) -> Result<Self> {
        let classes = yolo_classes(dir)?;
        let images_dir = if dir.join("images").is_dir() {
            dir.join("images")
        } else {
            dir.to_path_buf()
        };
        let labels_dir = if dir.join("labels").is_dir() {
            dir.join("labels")
        } else {
            images_dir.clone()
        };
        let mut image_files: Vec<PathBuf> = list(&images_dir)?
            .into_iter()
            .filter(|p| IMAGE_EXTENSIONS.contains(&extension(p).as_str()))
            .collect();
        image_files.sort();
        let stems: BTreeMap<String, usize> = image_files.iter().enumerate().map(|(i, p)| (stem(p), i)).collect();
        let mut images = Vec::with_capacity(image_files.len());
        for file in &image_files {
            let (width, height) = image_size(dir, &file_name(file), file, None)?;
            images.push(AnnotatedImage {
                path: file.clone(),
                width,
                height,
                boxes: Vec::new(),
            });
        }
        let mut label_files: Vec<PathBuf> = list(&labels_dir)?
            .into_iter()
            .filter(|p| extension(p) == "txt" && !YOLO_CLASS_FILES.contains(&file_name(p).as_str()))
            .collect();
        label_files.sort();
        for txt in &label_files {
            let Some(&i) = stems.get(&stem(txt)) else {
                return Err(whole(
                    txt,
                    "names a missing image: no PNG or JPEG of this name beside it",
                ));
            };
            let text = read_text(txt)?;
            let img = &mut images[i];
            for (n, line) in text.lines().enumerate() {
                let fields: Vec<&str> = line.split_whitespace().collect();
                if fields.is_empty() {
                    continue;
                }
                let entry = format!("line {}", n + 1);
                let class: usize = fields[0]
                    .parse()
                    .map_err(|_| at(txt, &entry, &format!("class '{}' is not an index", fields[0])))?;
                let label = classes.get(class).ok_or_else(|| {
                    at(
                        txt,
                        &entry,
                        &format!("class {class} is not among the {} class names", classes.len()),
                    )
                })?;
                let numbers = fields[1..]
                    .iter()
                    .map(|f| f.parse::<f64>())
                    .collect::<std::result::Result<Vec<f64>, _>>()
                    .map_err(|_| at(txt, &entry, "expected `class cx cy w h`, numbers"))?;
                let [cx, cy, w, h] = match numbers[..] {
                    [] => return Err(at(txt, &entry, &format!("label '{label}' has no box"))),
                    [cx, cy, w, h] => [cx, cy, w, h],
                    _ => return Err(at(txt, &entry, "expected `class cx cy w h` (5 fields)")),
                };
                let (iw, ih) = (img.width as f64, img.height as f64);
                let bbox = [(cx - w / 2.0) * iw, (cy - h / 2.0) * ih, w * iw, h * ih];
                let rect = pixel_box(txt, &entry, bbox, img.width, img.height)?;
                img.boxes.push(LabelledBox {
                    label: label.clone(),
                    rect,
                });
            }
        }
        if images.is_empty() {
            return Err(whole(&images_dir, "a YOLO folder without PNG or JPEG images"));
        }
        Ok(Self {
            source: dir.to_path_buf(),
            format: Format::Yolo,
            images,
        })
    }

    /// Reads one Pascal VOC XML file, or every `.xml` of a folder in name order.
    pub fn read_voc(path: &Path) -> Result<Self> {
        let files = if path.is_dir() {
            let mut files: Vec<PathBuf> = list(path)?.into_iter().filter(|p| extension(p) == "xml").collect();
            files.sort();
            files
        } else {
            vec![path.to_path_buf()]
        };
        let images = files.iter().map(|f| voc_file(f)).collect::<Result<Vec<_>>>()?;
        Ok(Self {
            source: path.to_path_buf(),
            format: Format::Voc,
            images,
        })
    }

    /// The labels drawn, in order, each once.
    pub fn labels(&self) -> Vec<&str> {
        let mut labels: Vec<&str> = self
            .images
            .iter()
            .flat_map(|i| i.boxes.iter().map(|b| b.label.as_str()))
            .collect();
        labels.sort_unstable();
        labels.dedup();
        labels
    }

    /// How many boxes the file holds.
    pub fn box_count(&self) -> usize {
        self.images.iter().map(|i| i.boxes.len()).sum()
    }

    /// The frames of `range` (numbered from 1), with their numbers; an error when the range
    /// passes the last frame.
    pub fn frames(&self, range: FrameRange) -> Result<Vec<(usize, &AnnotatedImage)>> {
        if range.last > self.images.len() {
            return Err(whole(
                &self.source,
                &format!("frames {range} asked for, but it holds {} frame(s)", self.images.len()),
            ));
        }
        Ok((range.first..=range.last).map(|n| (n, &self.images[n - 1])).collect())
    }
}

#[derive(Deserialize)]
struct Coco {
    images: Vec<CocoImage>,
    #[serde(default)]
    annotations: Vec<CocoAnnotation>,
    categories: Vec<CocoCategory>,
}

#[derive(Deserialize)]
struct CocoImage {
    id: i64,
    file_name: String,
    width: Option<usize>,
    height: Option<usize>,
}

#[derive(Deserialize)]
struct CocoAnnotation {
    id: Option<i64>,
    image_id: i64,
    category_id: i64,
    bbox: Option<Vec<f64>>,
}

#[derive(Deserialize)]
struct CocoCategory {
    id: i64,
    name: String,
}

/// The class names of a YOLO folder, index order.
fn yolo_classes(dir: &Path) -> Result<Vec<String>> {
    let Some(file) = YOLO_CLASS_FILES.iter().map(|n| dir.join(n)).find(|p| p.is_file()) else {
        return Err(whole(
            dir,
            &format!(
                "a YOLO folder needs its class names: none of {} found",
                YOLO_CLASS_FILES.join(", ")
            ),
        ));
    };
    let text = read_text(&file)?;
    let names: Vec<String> = if extension(&file) == "yaml" {
        yaml_names(&file, &text)?
    } else {
        text.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .map(String::from)
            .collect()
    };
    if names.is_empty() {
        return Err(whole(&file, "names no class"));
    }
    Ok(names)
}

/// `names:` of a YOLO `data.yaml`: a flow list `[a, b]`, or a map `0: a` from index to name.
fn yaml_names(file: &Path, text: &str) -> Result<Vec<String>> {
    use crate::geometry::yaml::{parse, Node};
    let doc = parse(text).map_err(|e| whole(file, &e))?;
    let scalar = |n: &Node| match n {
        Node::Scalar(s) => Ok(s.clone()),
        _ => Err(at(file, "names", "a class name that is not a single value")),
    };
    match doc.get("names") {
        Some(Node::Seq(items)) => items.iter().map(scalar).collect(),
        Some(Node::Map(map)) => {
            let mut out = Vec::new();
            for (i, key) in map.keys().enumerate() {
                if key.parse::<usize>().ok() != Some(i) {
                    return Err(at(
                        file,
                        "names",
                        &format!("key '{key}': expected the indices 0, 1, ... in order"),
                    ));
                }
                out.push(map.text(key).map_err(|e| at(file, "names", &e))?.to_string());
            }
            Ok(out)
        }
        _ => Err(at(file, "names", "missing: expected a list or a map of class names")),
    }
}

/// One Pascal VOC file.
fn voc_file(file: &Path) -> Result<AnnotatedImage> {
    let text = read_text(file)?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| whole(file, &format!("not XML: {e}")))?;
    let root = doc.root_element();
    if root.tag_name().name() != "annotation" {
        return Err(whole(file, "not Pascal VOC: the root element is not <annotation>"));
    }
    let filename = text_of(root, "filename").ok_or_else(|| whole(file, "no <filename>"))?;
    let dir = file.parent().unwrap_or(Path::new("."));
    let candidates = [
        Some(dir.join(filename)),
        dir.parent().map(|p| p.join("JPEGImages").join(filename)),
        text_of(root, "path").map(PathBuf::from),
    ];
    let entry = format!("image {filename}");
    let image = candidates
        .iter()
        .flatten()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| {
            at(
                file,
                &entry,
                "names a missing image (looked beside the file and in ../JPEGImages)",
            )
        })?;
    let declared = child(root, "size").and_then(|s| {
        let w = text_of(s, "width")?.parse().ok()?;
        let h = text_of(s, "height")?.parse().ok()?;
        Some((w, h))
    });
    let (width, height) = image_size(file, &entry, &image, declared)?;
    let mut boxes = Vec::new();
    for (n, obj) in root.children().filter(|c| c.has_tag_name("object")).enumerate() {
        let label = text_of(obj, "name").unwrap_or("");
        let entry = format!("object {} ('{label}')", n + 1);
        if label.is_empty() {
            return Err(at(file, &entry, "an object without a <name>"));
        }
        let Some(b) = child(obj, "bndbox") else {
            return Err(at(file, &entry, &format!("label '{label}' has no box (no <bndbox>)")));
        };
        let mut v = [0.0; 4];
        for (slot, name) in v.iter_mut().zip(["xmin", "ymin", "xmax", "ymax"]) {
            *slot = text_of(b, name)
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or_else(|| at(file, &entry, &format!("<{name}> missing or not a number")))?;
        }
        let rect = pixel_box(file, &entry, [v[0], v[1], v[2] - v[0], v[3] - v[1]], width, height)?;
        boxes.push(LabelledBox {
            label: label.to_string(),
            rect,
        });
    }
    Ok(AnnotatedImage {
        path: image,
        width,
        height,
        boxes,
    })
}

/// The first child element of `n` named `name`.
fn child<'a, 'input>(n: roxmltree::Node<'a, 'input>, name: &str) -> Option<roxmltree::Node<'a, 'input>> {
    n.children().find(|c| c.has_tag_name(name))
}

/// The trimmed text of `n`'s child `name`.
fn text_of<'a>(n: roxmltree::Node<'a, '_>, name: &str) -> Option<&'a str> {
    child(n, name).and_then(|c| c.text()).map(str::trim)
}

/// A box `[x, y, w, h]` in pixels checked against its image and [`MIN_BOX_SIDE`], rounded to
/// whole pixels (each edge to the nearest).
fn pixel_box(file: &Path, entry: &str, [x, y, w, h]: [f64; 4], width: usize, height: usize) -> Result<Rect> {
    let shown = format!("[{x}, {y}, {w}, {h}]");
    if ![x, y, w, h].iter().all(|v| v.is_finite()) {
        return Err(at(
            file,
            entry,
            &format!("box {shown} has a value that is not a number"),
        ));
    }
    if w <= 0.0 || h <= 0.0 {
        return Err(at(file, entry, &format!("empty box {shown}")));
    }
    let (fw, fh) = (width as f64, height as f64);
    if x < -EDGE_TOLERANCE || y < -EDGE_TOLERANCE || x + w > fw + EDGE_TOLERANCE || y + h > fh + EDGE_TOLERANCE {
        return Err(at(
            file,
            entry,
            &format!("box {shown} lies outside the {width}x{height} image"),
        ));
    }
    let edge = |v: f64, max: f64| v.round().clamp(0.0, max) as usize;
    let (x0, y0, x1, y1) = (edge(x, fw), edge(y, fh), edge(x + w, fw), edge(y + h, fh));
    let rect = Rect::new(x0, y0, x1 - x0, y1 - y0);
    if rect.w < MIN_BOX_SIDE || rect.h < MIN_BOX_SIDE {
        return Err(at(
            file,
            entry,
            &format!("box {shown} is smaller than {MIN_BOX_SIDE} x {MIN_BOX_SIDE} px"),
        ));
    }
    Ok(rect)
}

/// The size of an image that must exist: read from its header, and checked against the size the
/// annotation declares.
fn image_size(file: &Path, entry: &str, image: &Path, declared: Option<(usize, usize)>) -> Result<(usize, usize)> {
    if !image.is_file() {
        return Err(at(file, entry, &format!("names a missing image {}", image.display())));
    }
    let (w, h) = ::image::image_dimensions(image)
        .map_err(|e| at(file, entry, &format!("cannot read image {}: {e}", image.display())))?;
    let (w, h) = (w as usize, h as usize);
    if let Some((dw, dh)) = declared {
        if (dw, dh) != (w, h) {
            return Err(at(
                file,
                entry,
                &format!("declares {dw}x{dh} but image {} is {w}x{h}", image.display()),
            ));
        }
    }
    Ok((w, h))
}

fn at(path: &Path, entry: &str, reason: &str) -> Error {
    Error::Annotations {
        path: path.to_path_buf(),
        entry: entry.to_string(),
        reason: reason.to_string(),
    }
}

fn whole(path: &Path, reason: &str) -> Error {
    at(path, "", reason)
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| whole(path, &format!("cannot read: {e}")))
}

fn list(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| whole(dir, &format!("cannot list: {e}")))?;
    Ok(entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect())
}

fn has_any(dir: &Path, extensions: &[&str]) -> bool {
    list(dir).is_ok_and(|files| files.iter().any(|p| extensions.contains(&extension(p).as_str())))
}

fn extension(p: &Path) -> String {
    p.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/annotations");

    fn fixture(p: &str) -> PathBuf {
        Path::new(FIXTURES).join(p)
    }

    /// The boxes every fixture holds: frame 1 a 'buoy' and a 'post', frame 2 one 'buoy', frame 3
    /// none.
    fn expected() -> Vec<Vec<LabelledBox>> {
        let b = |label: &str, x, y, w, h| LabelledBox {
            label: label.into(),
            rect: Rect::new(x, y, w, h),
        };
        vec![
            vec![b("buoy", 4, 6, 12, 10), b("post", 40, 8, 10, 30)],
            vec![b("buoy", 20, 20, 16, 16)],
            vec![],
        ]
    }

    fn boxes(a: &Annotations) -> Vec<Vec<LabelledBox>> {
        a.images.iter().map(|i| i.boxes.clone()).collect()
    }

    #[test]
    fn coco_yolo_and_voc_give_the_same_boxes() {
        for (path, format) in [
            ("coco/annotations.json", Format::Coco),
            ("yolo", Format::Yolo),
            ("yolo-yaml", Format::Yolo),
            ("voc", Format::Voc),
        ] {
            let a = Annotations::open(fixture(path)).unwrap();
            assert_eq!(a.format, format, "{path}");
            assert_eq!(boxes(&a), expected(), "{path}");
            assert_eq!((a.images[0].width, a.images[0].height), (64, 48), "{path}");
            assert!(a.images.iter().all(|i| i.path.is_file()), "{path}");
            assert_eq!(a.labels(), ["buoy", "post"]);
            assert_eq!(a.box_count(), 3);
        }
    }

    #[test]
    fn frame_ranges_are_numbered_from_one() {
        let a = Annotations::open(fixture("coco/annotations.json")).unwrap();
        let r: FrameRange = "2-3".parse().unwrap();
        let frames = a.frames(r).unwrap();
        assert_eq!(frames.iter().map(|(n, _)| *n).collect::<Vec<_>>(), [2, 3]);
        assert_eq!(frames[0].1.boxes.len(), 1);
        assert_eq!("2".parse::<FrameRange>().unwrap(), FrameRange { first: 2, last: 2 });
        for bad in ["0-2", "3-2", "a-b", ""] {
            assert!(bad.parse::<FrameRange>().is_err(), "{bad}");
        }
        let err = a.frames("2-9".parse().unwrap()).unwrap_err().to_string();
        assert!(err.contains("holds 3 frame"), "{err}");
    }

    /// The fixture folder copied into a temporary one, `edit` applied to `file` there.
    fn edited(folder: &str, file: &str, edit: impl Fn(String) -> String) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        for entry in std::fs::read_dir(fixture(folder)).unwrap() {
            let p = entry.unwrap().path();
            std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
        }
        let target = dir.path().join(file);
        let text = std::fs::read_to_string(&target).unwrap();
        std::fs::write(&target, edit(text)).unwrap();
        dir
    }

    fn coco_error(edit: impl Fn(String) -> String) -> String {
        let dir = edited("coco", "annotations.json", edit);
        Annotations::open(dir.path().join("annotations.json"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn coco_errors_name_the_file_and_the_entry() {
        let err = coco_error(|t| t.replace("\"images\"", "\"images\" x"));
        assert!(
            err.contains("annotations.json") && err.contains("not COCO JSON"),
            "{err}"
        );
        let err = coco_error(|t| t.replace("b.png", "missing.png"));
        assert!(
            err.contains("image 2 (missing.png)") && err.contains("missing image"),
            "{err}"
        );
        let err = coco_error(|t| t.replace("[20, 20, 16, 16]", "[50, 20, 16, 16]"));
        assert!(
            err.contains("annotation 3") && err.contains("outside the 64x48 image"),
            "{err}"
        );
        let err = coco_error(|t| t.replace("[20, 20, 16, 16]", "[20, 20, 0, 16]"));
        assert!(err.contains("annotation 3") && err.contains("empty box"), "{err}");
        let err = coco_error(|t| t.replace("[20, 20, 16, 16]", "[20, 20, 7, 16]"));
        assert!(
            err.contains("annotation 3") && err.contains("smaller than 8 x 8"),
            "{err}"
        );
        let err = coco_error(|t| t.replace(", \"bbox\": [20, 20, 16, 16]", ""));
        assert!(
            err.contains("annotation 3") && err.contains("'buoy' has no box"),
            "{err}"
        );
        let err = coco_error(|t| {
            t.replace(
                "\"width\": 64, \"height\": 48}, {\"id\": 2",
                "\"width\": 60, \"height\": 48}, {\"id\": 2",
            )
        });
        assert!(
            err.contains("image 1 (a.png)") && err.contains("declares 60x48"),
            "{err}"
        );
    }

    #[test]
    fn yolo_errors_name_the_file_and_the_line() {
        let yolo = |edit: &dyn Fn(String) -> String| {
            let dir = edited("yolo", "a.txt", edit);
            Annotations::open(dir.path()).unwrap_err().to_string()
        };
        let err = yolo(&|t| format!("{t}0 0.95 0.5 0.2 0.2\n"));
        assert!(err.contains("a.txt, line 3") && err.contains("outside"), "{err}");
        let err = yolo(&|t| format!("{t}1\n"));
        assert!(
            err.contains("a.txt, line 3") && err.contains("'post' has no box"),
            "{err}"
        );
        let err = yolo(&|t| format!("{t}7 0.5 0.5 0.2 0.2\n"));
        assert!(
            err.contains("line 3") && err.contains("class 7 is not among the 2"),
            "{err}"
        );
        let err = yolo(&|t| format!("{t}0 0.5 0.5 0.05 0.2\n"));
        assert!(err.contains("line 3") && err.contains("smaller than 8"), "{err}");
        let err = yolo(&|t| format!("{t}0 0.5 oops 0.2 0.2\n"));
        assert!(err.contains("line 3") && err.contains("numbers"), "{err}");
        // A label file whose image is missing.
        let dir = edited("yolo", "a.txt", |t| t);
        std::fs::write(dir.path().join("z.txt"), "0 0.5 0.5 0.5 0.5\n").unwrap();
        let err = Annotations::open(dir.path()).unwrap_err().to_string();
        assert!(err.contains("z.txt") && err.contains("missing image"), "{err}");
        // No class names.
        let dir = edited("yolo", "a.txt", |t| t);
        std::fs::remove_file(dir.path().join("classes.txt")).unwrap();
        let err = Annotations::read_yolo(dir.path()).unwrap_err().to_string();
        assert!(err.contains("classes.txt, obj.names, data.yaml"), "{err}");
    }

    #[test]
    fn voc_errors_name_the_file_and_the_object() {
        let voc = |edit: &dyn Fn(String) -> String| {
            let dir = edited("voc", "a.xml", edit);
            Annotations::open(dir.path()).unwrap_err().to_string()
        };
        let err = voc(&|t| t.replace("</annotation>", ""));
        assert!(err.contains("a.xml") && err.contains("not XML"), "{err}");
        let err = voc(&|t| t.replace("<filename>a.png", "<filename>gone.png"));
        assert!(
            err.contains("a.xml, image gone.png") && err.contains("missing image"),
            "{err}"
        );
        let err = voc(&|t| t.replace("<xmax>50</xmax>", "<xmax>70</xmax>"));
        assert!(err.contains("object 2 ('post')") && err.contains("outside"), "{err}");
        let err = voc(&|t| t.replace("<xmax>50</xmax>", "<xmax>40</xmax>"));
        assert!(err.contains("object 2 ('post')") && err.contains("empty box"), "{err}");
        let err = voc(&|t| t.replace("<xmax>50</xmax>", "<xmax>45</xmax>"));
        assert!(err.contains("object 2") && err.contains("smaller than 8"), "{err}");
        let err = voc(&|t| {
            let start = t.find("<bndbox>").unwrap();
            let end = t.find("</bndbox>").unwrap() + "</bndbox>".len();
            format!("{}{}", &t[..start], &t[end..])
        });
        assert!(err.contains("object 1 ('buoy')") && err.contains("has no box"), "{err}");
    }

    #[test]
    fn data_yaml_names_may_be_a_map_from_index() {
        let file = Path::new("data.yaml");
        assert_eq!(
            yaml_names(file, "names:\n  0: buoy\n  1: post\n").unwrap(),
            ["buoy", "post"]
        );
        let err = yaml_names(file, "names:\n  1: buoy\n").unwrap_err().to_string();
        assert!(err.contains("indices 0, 1"), "{err}");
        assert!(yaml_names(file, "nc: 2\n").is_err());
    }

    #[test]
    fn unknown_files_are_refused() {
        let err = Annotations::open(fixture("coco/a.png")).unwrap_err().to_string();
        assert!(err.contains("not an annotation file"), "{err}");
        let err = Annotations::open(fixture("nowhere")).unwrap_err().to_string();
        assert!(err.contains("no such file"), "{err}");
    }
}
