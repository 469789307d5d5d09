//! `run.mp4`: RGB frames encoded to H.264 (OpenH264, built from source) in an MP4 container,
//! playable anywhere.

use anyhow::{Context, Result};
use mp4::{AvcConfig, FourCC, MediaConfig, Mp4Config, Mp4Sample, Mp4Writer, TrackConfig};
use openh264::encoder::{BitRate, Encoder, EncoderConfig, FrameRate};
use openh264::formats::{RgbSliceU8, YUVBuffer};
use openh264::OpenH264API;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// The MP4 track's clock: ticks per second.
const TIMESCALE: u32 = 90_000;

/// The NAL units of an Annex-B byte stream (start codes removed).
pub fn nal_units(stream: &[u8]) -> Vec<&[u8]> {
    let mut starts = Vec::new();
    let mut i = 0;
    while i + 3 <= stream.len() {
        if stream[i..i + 3] == [0, 0, 1] {
            starts.push(i + 3);
            i += 3;
        } else {
            i += 1;
        }
    }
    starts
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let mut end = starts.get(k + 1).map_or(stream.len(), |n| n - 3);
            // A four-byte start code leaves its leading zero behind.
            while end > s && stream[end - 1] == 0 && k + 1 < starts.len() {
                end -= 1;
            }
            &stream[s..end]
        })
        .filter(|n| !n.is_empty())
        .collect()
}

/// H.264 NAL unit types used here.
const NAL_IDR: u8 = 5;
const NAL_SPS: u8 = 7;
const NAL_PPS: u8 = 8;

/// Writes frames of `width` × `height` at `fps` into an MP4 file.
pub struct VideoWriter {
    encoder: Encoder,
    mp4: Option<Mp4Writer<BufWriter<File>>>,
    file: Option<BufWriter<File>>,
    size: (usize, usize),
    frame_ticks: u32,
    frames: u64,
}

impl VideoWriter {
    /// A writer creating `path`. Both sides must be even (H.264's 4:2:0 chroma).
    pub fn create(path: &Path, width: usize, height: usize, fps: f64) -> Result<Self> {
        anyhow::ensure!(
            width.is_multiple_of(2) && height.is_multiple_of(2) && width > 0 && height > 0,
            "video size {width} × {height}: both sides must be even"
        );
        anyhow::ensure!(fps > 0.0 && fps <= 120.0, "video rate {fps} fps");
        let config = EncoderConfig::new()
            .max_frame_rate(FrameRate::from_hz(fps as f32))
            .bitrate(BitRate::from_bps(1_200_000));
        let encoder = Encoder::with_api_config(OpenH264API::from_source(), config)
            .context("starting the H.264 encoder")?;
        let file =
            BufWriter::new(File::create(path).with_context(|| format!("{}", path.display()))?);
        Ok(Self {
            encoder,
            mp4: None,
            file: Some(file),
            size: (width, height),
            frame_ticks: (f64::from(TIMESCALE) / fps).round() as u32,
            frames: 0,
        })
    }

    /// Appends one frame (RGB, 3 bytes a pixel, top row first).
    pub fn push(&mut self, rgb: &[u8]) -> Result<()> {
        let (w, h) = self.size;
        anyhow::ensure!(rgb.len() == w * h * 3, "frame of {} bytes", rgb.len());
        let yuv = YUVBuffer::from_rgb_source(RgbSliceU8::new(rgb, (w, h)));
        let stream = self
            .encoder
            .encode(&yuv)
            .context("encoding a frame")?
            .to_vec();
        let nals = nal_units(&stream);
        if self.mp4.is_none() {
            let find = |t: u8| nals.iter().find(|n| n[0] & 0x1f == t).map(|n| n.to_vec());
            let (Some(sps), Some(pps)) = (find(NAL_SPS), find(NAL_PPS)) else {
                anyhow::bail!("the first frame carries no SPS / PPS");
            };
            let config = Mp4Config {
                major_brand: "isom".parse::<FourCC>().expect("four letters"),
                minor_version: 512,
                compatible_brands: ["isom", "iso2", "avc1", "mp41"]
                    .iter()
                    .map(|b| b.parse().expect("four letters"))
                    .collect(),
                timescale: TIMESCALE,
            };
            let file = self.file.take().context("video already finished")?;
            let mut mp4 = Mp4Writer::write_start(file, &config)?;
            mp4.add_track(&TrackConfig {
                track_type: mp4::TrackType::Video,
                timescale: TIMESCALE,
                language: "und".into(),
                media_conf: MediaConfig::AvcConfig(AvcConfig {
                    width: w as u16,
                    height: h as u16,
                    seq_param_set: sps,
                    pic_param_set: pps,
                }),
            })?;
            self.mp4 = Some(mp4);
        }
        // The sample: the picture's NAL units, each behind its 4-byte length (AVCC).
        let mut bytes = Vec::with_capacity(stream.len());
        let mut sync = false;
        for n in nals
            .iter()
            .filter(|n| !matches!(n[0] & 0x1f, NAL_SPS | NAL_PPS))
        {
            sync |= n[0] & 0x1f == NAL_IDR;
            bytes.extend_from_slice(&(n.len() as u32).to_be_bytes());
            bytes.extend_from_slice(n);
        }
        let mp4 = self.mp4.as_mut().expect("track added above");
        mp4.write_sample(
            1,
            &Mp4Sample {
                start_time: self.frames * u64::from(self.frame_ticks),
                duration: self.frame_ticks,
                rendering_offset: 0,
                is_sync: sync,
                bytes: bytes.into(),
            },
        )?;
        self.frames += 1;
        Ok(())
    }

    /// Writes the container's index; returns the number of frames.
    pub fn finish(mut self) -> Result<u64> {
        let mut mp4 = self.mp4.take().context("no frame in the video")?;
        mp4.write_end()?;
        Ok(self.frames)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_annex_b_stream_splits_into_its_nal_units() {
        let s = [
            0, 0, 0, 1, 0x67, 1, 2, 0, 0, 1, 0x68, 3, 0, 0, 0, 1, 0x65, 4, 5, 0,
        ];
        assert_eq!(
            nal_units(&s),
            vec![&[0x67, 1, 2][..], &[0x68, 3][..], &[0x65, 4, 5, 0][..]]
        );
    }

    #[test]
    fn frames_make_a_playable_mp4() {
        let dir = std::env::temp_dir().join(format!("pacc-video-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.mp4");
        let (w, h) = (64, 48);
        let mut v = VideoWriter::create(&path, w, h, 30.0).unwrap();
        for f in 0..45u8 {
            let rgb: Vec<u8> = (0..w * h)
                .flat_map(|i| [f * 5, (i % 251) as u8, 128])
                .collect();
            v.push(&rgb).unwrap();
        }
        assert_eq!(v.finish().unwrap(), 45);
        let file = File::open(&path).unwrap();
        let size = file.metadata().unwrap().len();
        let r = mp4::Mp4Reader::read_header(std::io::BufReader::new(file), size).unwrap();
        let track = r.tracks().values().next().unwrap();
        assert_eq!(track.sample_count(), 45);
        assert_eq!((track.width(), track.height()), (64, 48));
        assert!(
            (r.duration().as_secs_f64() - 1.5).abs() < 1e-3,
            "{:?}",
            r.duration()
        );
        assert!(track.media_type().unwrap() == mp4::MediaType::H264);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_odd_size_is_refused() {
        let p = std::env::temp_dir().join("pacc-odd.mp4");
        assert!(VideoWriter::create(&p, 63, 48, 30.0).is_err());
    }
}
