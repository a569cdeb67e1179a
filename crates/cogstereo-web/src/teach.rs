//! Teaching and recognising through the web: the forms, the limits on what is uploaded, the
//! lesson handed to the store (`cogstereo_store::teach`, the same as `cogstereo learn`), and the
//! samples' thumbnails.

use crate::dto::LearnAnswer;
use crate::error::{Result, WebError};
use crate::state::{App, Limits};
use axum::extract::Multipart;
use cogstereo::recognition::detect;
use cogstereo::report::DetectionReport;
use cogstereo::{ColorImage, Rect};
use cogstereo_store::teach::{Lesson, LessonImage};
use cogstereo_store::{content_hash, KnowledgeBase, SessionId};
use std::io::Cursor;
use utoipa::ToSchema;

/// Longest side of a sample's thumbnail, in pixels.
const THUMBNAIL_PX: u32 = 96;

/// `POST /api/learn`: `image` or `frame`, with `label` and `rect`.
#[derive(Debug, Default, ToSchema)]
pub struct LearnForm {
    /// An image file (PNG or JPEG); or give `frame`.
    #[schema(value_type = Option<String>, format = Binary)]
    pub image: Option<Vec<u8>>,
    /// A frame of the source, from 0, in place of `image` (its left image is taught).
    pub frame: Option<usize>,
    /// The entity's label.
    pub label: Option<String>,
    /// The box `x,y,w,h` in pixels.
    pub rect: Option<String>,
    /// "true": a counter-example, "not this label".
    pub negative: Option<bool>,
    #[schema(ignore)]
    pub image_name: Option<String>,
}

/// `POST /api/recognize`: `image`.
#[derive(Debug, Default, ToSchema)]
pub struct RecognizeForm {
    /// An image file (PNG or JPEG).
    #[schema(value_type = String, format = Binary)]
    pub image: Vec<u8>,
    #[schema(ignore)]
    pub image_name: Option<String>,
}

fn bad_multipart(e: axum::extract::multipart::MultipartError) -> WebError {
    if e.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
        WebError::TooLarge(format!("the upload is too large: {e}"))
    } else {
        WebError::BadRequest(format!("the form cannot be read: {e}"))
    }
}

/// The fields of a multipart form, by name: text fields and one file.
async fn fields(mut multipart: Multipart) -> Result<Vec<(String, Option<String>, Vec<u8>)>> {
    let mut out = Vec::new();
    while let Some(field) = multipart.next_field().await.map_err(bad_multipart)? {
        let name = field.name().unwrap_or_default().to_string();
        let file = field.file_name().map(str::to_string);
        let bytes = field.bytes().await.map_err(bad_multipart)?;
        out.push((name, file, bytes.to_vec()));
    }
    Ok(out)
}

fn text(name: &str, bytes: Vec<u8>) -> Result<String> {
    String::from_utf8(bytes).map_err(|_| WebError::BadRequest(format!("field '{name}' is not UTF-8 text")))
}

impl LearnForm {
    pub async fn read(multipart: Multipart) -> Result<Self> {
        let mut form = Self::default();
        for (name, file, bytes) in fields(multipart).await? {
            match name.as_str() {
                "image" => {
                    form.image = Some(bytes);
                    form.image_name = file;
                }
                "frame" => {
                    let t = text(&name, bytes)?;
                    form.frame =
                        Some(t.trim().parse().map_err(|_| {
                            WebError::BadRequest(format!("frame '{t}' is not a frame index (0, 1, ...)"))
                        })?);
                }
                "label" => form.label = Some(text(&name, bytes)?),
                "rect" => form.rect = Some(text(&name, bytes)?),
                "negative" => {
                    let t = text(&name, bytes)?;
                    form.negative = Some(match t.trim() {
                        "true" | "1" | "on" => true,
                        "false" | "0" | "" => false,
                        other => return Err(WebError::BadRequest(format!("negative '{other}' is not true or false"))),
                    });
                }
                other => return Err(WebError::BadRequest(format!("unknown field '{other}'"))),
            }
        }
        Ok(form)
    }
}

impl RecognizeForm {
    pub async fn read(multipart: Multipart) -> Result<Self> {
        let mut image = None;
        for (name, file, bytes) in fields(multipart).await? {
            match name.as_str() {
                "image" => image = Some((bytes, file)),
                other => return Err(WebError::BadRequest(format!("unknown field '{other}'"))),
            }
        }
        let (image, image_name) =
            image.ok_or_else(|| WebError::BadRequest("give the image as the field 'image'".into()))?;
        Ok(Self { image, image_name })
    }
}

/// Refuses an upload whose image would decode to more than the limit's pixels, from its header
/// alone (before any pixel is decoded).
pub fn check_pixels(bytes: &[u8], name: &str, limits: &Limits) -> Result<()> {
    let not_image = |e: String| WebError::BadRequest(format!("{name} is not a PNG or JPEG image: {e}"));
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| not_image(e.to_string()))?;
    let (w, h) = reader.into_dimensions().map_err(|e| not_image(e.to_string()))?;
    let pixels = u64::from(w) * u64::from(h);
    if pixels > limits.max_pixels {
        return Err(WebError::TooLarge(format!(
            "{name} is {w} x {h} = {pixels} pixels; the limit is {} (--max-pixels)",
            limits.max_pixels
        )));
    }
    Ok(())
}

/// Decodes an upload within the limits.
fn decode_upload(bytes: &[u8], name: &str, limits: &Limits) -> Result<ColorImage> {
    check_pixels(bytes, name, limits)?;
    ColorImage::decode(bytes, name).map_err(|e| WebError::BadRequest(e.to_string()))
}

fn parse_rect(text: &str) -> Result<Rect> {
    text.parse::<Rect>()
        .map_err(|e| WebError::BadRequest(format!("rect: {e}")))
}

/// One lesson: the box on the image (or frame), learnt as one session through the store's
/// transaction; then the knowledge reloaded and, for a frame, that frame looked at again.
pub fn learn(app: &App, form: LearnForm) -> Result<LearnAnswer> {
    let label = form
        .label
        .ok_or_else(|| WebError::BadRequest("give the entity's label as the field 'label'".into()))?;
    let rect = parse_rect(
        form.rect
            .as_deref()
            .ok_or_else(|| WebError::BadRequest("give the box as the field 'rect' (x,y,w,h)".into()))?,
    )?;
    let image = match (form.image, form.frame) {
        (Some(bytes), None) => {
            let name = format!("upload {}", form.image_name.as_deref().unwrap_or("image"));
            decode_upload(&bytes, &name, &app.limits)?;
            LessonImage::decode(&bytes, &name, Some(rect))?
        }
        (None, Some(i)) => match app.frames.left_file(i) {
            Some(path) => LessonImage::open(&path, Some(rect))?,
            None => {
                let (left, _) = app.load(i)?;
                let name = format!("{} frame {i}", app.frames.info().name);
                LessonImage::from_image(left, &name, Some(rect))
            }
        },
        (Some(_), Some(_)) => return Err(WebError::BadRequest("give 'image' or 'frame', not both".into())),
        (None, None) => return Err(WebError::BadRequest("give an 'image' file or a 'frame' index".into())),
    };
    app.keep_image(&image.content_hash, &image.image)?;
    let lesson = Lesson {
        label,
        preset: app.preset,
        negative: form.negative.unwrap_or(false),
        images: vec![image],
    };
    let mut kb = KnowledgeBase::open(&app.kb)?;
    let learnt = cogstereo_store::teach::learn(&mut kb, &lesson, &mut |_| {})?;
    drop(kb);
    let mut sessions = vec![learnt.session];
    sessions.extend(learnt.counter_examples.map(|c| c.session));
    app.push_undo(sessions)?;
    let version = app.reload()?;
    let detections = form.frame.map(|i| app.process(i)).transpose()?;
    Ok(LearnAnswer {
        learnt: serde_json::to_value(&learnt).map_err(|e| WebError::Internal(e.to_string()))?,
        version,
        detections,
    })
}

/// The learnt entities found in an uploaded image, as `cogstereo recognize --json` gives them.
pub fn recognize(app: &App, form: crate::teach::RecognizeForm) -> Result<crate::dto::RecognizeAnswer> {
    let name = format!("upload {}", form.image_name.as_deref().unwrap_or("image"));
    let img = decode_upload(&form.image, &name, &app.limits)?;
    let cognizers = app.cognizers()?;
    let pipeline = &app.config.pipeline;
    let found = if cognizers.is_empty() {
        Vec::new()
    } else {
        detect(&img, &cognizers, &pipeline.sampling, &pipeline.recognition)?
    };
    let detections = found
        .iter()
        .map(|d| serde_json::to_value(DetectionReport::from(d)).map_err(|e| WebError::Internal(e.to_string())))
        .collect::<Result<Vec<_>>>()?;
    Ok(crate::dto::RecognizeAnswer {
        width: img.width(),
        height: img.height(),
        detections,
    })
}

pub fn encode_png(img: &ColorImage) -> Result<Vec<u8>> {
    encode_rgb(&img.to_rgb8())
}

fn encode_rgb(img: &image::RgbImage) -> Result<Vec<u8>> {
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| WebError::Internal(format!("cannot encode PNG: {e}")))?;
    Ok(out.into_inner())
}

/// The image a sample was taught from, if the server has it: one it was taught through this
/// server, or a frame file of the source with the same content hash. No other file is read.
fn sample_source(app: &App, source: &str, hash: &str) -> Result<Option<ColorImage>> {
    if let Some(img) = app.kept_image(hash)? {
        return Ok(Some(img));
    }
    for path in app.frames.left_files() {
        let shown = path.display().to_string();
        let same = source == shown || source.starts_with(&format!("{shown} ("));
        if !same {
            continue;
        }
        let bytes = std::fs::read(&path).map_err(|e| WebError::NotFound(format!("{shown}: {e}")))?;
        if content_hash(&bytes) == hash {
            let img = ColorImage::decode(&bytes, &shown)?;
            app.keep_image(hash, &img)?;
            return Ok(Some(img));
        }
    }
    Ok(None)
}

/// Sample `j` of session `id` as a PNG thumbnail of its crop.
pub fn sample_thumbnail(app: &App, id: SessionId, j: usize) -> Result<Vec<u8>> {
    let kb = KnowledgeBase::open_read_only(&app.kb)?;
    let session = kb
        .entities()?
        .into_iter()
        .flat_map(|e| e.sessions)
        .find(|s| s.id == id)
        .ok_or_else(|| WebError::NotFound(format!("no session {id}")))?;
    let sample = session
        .samples
        .get(j)
        .ok_or_else(|| WebError::NotFound(format!("session {id} has {} sample(s)", session.samples.len())))?;
    let img = sample_source(app, &sample.source, &sample.content_hash)?.ok_or_else(|| {
        WebError::NotFound(format!(
            "the image of sample {j} of session {id} ({}) is not available to this server",
            sample.source
        ))
    })?;
    let rect = sample.crop.unwrap_or_else(|| img.rect());
    let crop = img.crop(rect)?.to_rgb8();
    let scale = f64::from(THUMBNAIL_PX) / f64::from(crop.width().max(crop.height()).max(1));
    let (w, h) = (
        ((f64::from(crop.width()) * scale).round() as u32).max(1),
        ((f64::from(crop.height()) * scale).round() as u32).max(1),
    );
    encode_rgb(&image::imageops::resize(
        &crop,
        w,
        h,
        image::imageops::FilterType::Triangle,
    ))
}
