//! BVH text → [`BvhFile`], exactly as written: joint names, channel order and units are kept.
//!
//! A hand-written tokenizer: the hierarchy is read token by token (joint names are the rest of
//! their line, so names with spaces survive), the motion section line by line, one frame a line.
//! Every number must be finite (`nan` and `inf`, which Rust's float parser accepts, are rejected),
//! and sizes are checked before anything is allocated from them.

use glam::Vec3;

use super::error::{BvhError, BvhErrorKind};

/// One motion channel of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    /// The channel's name as written in BVH files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Xposition => "Xposition",
            Self::Yposition => "Yposition",
            Self::Zposition => "Zposition",
            Self::Xrotation => "Xrotation",
            Self::Yrotation => "Yrotation",
            Self::Zrotation => "Zrotation",
        }
    }

    /// Parses a channel name (case-insensitive, as some exporters write `XPOSITION`).
    pub fn parse(name: &str) -> Option<Self> {
        [
            Self::Xposition,
            Self::Yposition,
            Self::Zposition,
            Self::Xrotation,
            Self::Yrotation,
            Self::Zrotation,
        ]
        .into_iter()
        .find(|c| c.name().eq_ignore_ascii_case(name))
    }

    /// The unit axis the channel moves or turns about.
    pub const fn axis(self) -> Vec3 {
        match self {
            Self::Xposition | Self::Xrotation => Vec3::X,
            Self::Yposition | Self::Yrotation => Vec3::Y,
            Self::Zposition | Self::Zrotation => Vec3::Z,
        }
    }

    /// Whether the channel is a rotation (in degrees) rather than a translation (file units).
    pub const fn is_rotation(self) -> bool {
        matches!(self, Self::Xrotation | Self::Yrotation | Self::Zrotation)
    }
}

/// One joint of a BVH hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    /// The name as written (trimmed).
    pub name: String,
    /// Index of the parent joint in [`BvhFile::joints`]; `None` for a ROOT.
    pub parent: Option<usize>,
    /// Offset from the parent joint in the parent's frame, in file units.
    pub offset: Vec3,
    /// The joint's channels in file order.
    pub channels: Vec<Channel>,
    /// Index of the joint's first channel within a frame's values.
    pub first_channel: usize,
    /// Offset of the joint's End Site in the joint's frame, if it has one.
    pub end_site: Option<Vec3>,
}

/// A BVH file as written: hierarchy (parents before children, file order) and motion.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhFile {
    pub joints: Vec<BvhJoint>,
    /// `Frames:` from the header; equals the number of frame lines.
    pub frame_count: usize,
    /// `Frame Time:` from the header, in seconds.
    pub frame_time_s: f64,
    /// All channel values, frame-major: `motion[frame * channel_count + channel]`, in file units
    /// and degrees.
    pub motion: Vec<f32>,
}

impl BvhFile {
    /// Number of channels per frame (the sum over joints).
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// The channel values of one frame, or `None` past the end.
    pub fn frame(&self, frame: usize) -> Option<&[f32]> {
        let stride = self.channel_count();
        let start = frame.checked_mul(stride)?;
        self.motion.get(start..start.checked_add(stride)?)
    }

    /// Index of the joint with this exact name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Frames per second from the frame time (unrounded).
    pub fn fps(&self) -> f64 {
        self.frame_time_s.recip()
    }

    /// Duration in seconds: frames × frame time.
    pub fn duration_s(&self) -> f64 {
        self.frame_count as f64 * self.frame_time_s
    }
}

/// Parses BVH text.
pub fn parse(text: &str) -> Result<BvhFile, BvhError> {
    let mut lexer = Lexer::new(text);
    lexer.expect_keyword("HIERARCHY")?;
    let mut joints: Vec<BvhJoint> = Vec::new();
    let mut channel_total = 0usize;
    loop {
        let Some((line, token)) = lexer.token() else {
            return Err(if joints.is_empty() {
                lexer.error(BvhErrorKind::NoRoot)
            } else {
                lexer.error(BvhErrorKind::MissingMotion)
            });
        };
        match token {
            "ROOT" => parse_joint(&mut lexer, line, None, &mut joints, &mut channel_total)?,
            "MOTION" if !joints.is_empty() => break,
            "MOTION" => {
                return Err(BvhError {
                    line,
                    kind: BvhErrorKind::NoRoot,
                });
            }
            other => {
                return Err(BvhError {
                    line,
                    kind: unexpected(
                        if joints.is_empty() {
                            "ROOT"
                        } else {
                            "ROOT or MOTION"
                        },
                        other,
                    ),
                });
            }
        }
    }

    lexer.expect_keyword("Frames:")?;
    let (frames_line, token) = lexer.expect_token("the frame count")?;
    let frames: u64 = token.parse().map_err(|_not_a_count| BvhError {
        line: frames_line,
        kind: BvhErrorKind::BadNumber {
            what: "the frame count",
            found: token.to_owned(),
        },
    })?;
    if frames == 0 {
        return Err(BvhError {
            line: frames_line,
            kind: BvhErrorKind::NoFrames(0),
        });
    }
    lexer.expect_keyword("Frame")?;
    lexer.expect_keyword("Time:")?;
    let (line, token) = lexer.expect_token("the frame time")?;
    let frame_time_s = parse_finite_f64(token)
        .filter(|t| *t > 0.0)
        .ok_or_else(|| BvhError {
            line,
            kind: BvhErrorKind::BadFrameTime(token.to_owned()),
        })?;
    lexer.expect_end_of_line()?;

    let too_large = || BvhError {
        line: frames_line,
        kind: BvhErrorKind::TooLarge {
            frames,
            channels: channel_total,
        },
    };
    let frame_count = usize::try_from(frames).map_err(|_too_wide| too_large())?;
    let value_count = frame_count
        .checked_mul(channel_total)
        .ok_or_else(too_large)?;
    // A value takes at least two bytes ("0 "), so a header that promises more values than the rest
    // of the file can hold is caught later as truncation; don't let it size the allocation.
    let mut motion = Vec::with_capacity(value_count.min(lexer.remaining() / 2 + 1));
    let mut frames_read = 0usize;
    let mut last_line = lexer.line;
    for (line, values) in lexer.remaining_lines() {
        let values = values.trim_ascii();
        if values.is_empty() {
            continue;
        }
        last_line = line;
        frames_read += 1;
        if frames_read > frame_count {
            continue;
        }
        // One pass: parse while counting; a wrong count wins over a bad token.
        let (mut found, mut bad) = (0usize, None);
        for token in values.split_ascii_whitespace() {
            found += 1;
            if found > channel_total || bad.is_some() {
                continue;
            }
            match parse_value(token) {
                Some(value) => motion.push(value),
                None => bad = Some(token),
            }
        }
        if found != channel_total {
            return Err(BvhError {
                line,
                kind: BvhErrorKind::ValueCount {
                    expected: channel_total,
                    found,
                },
            });
        }
        if let Some(token) = bad {
            return Err(BvhError {
                line,
                kind: BvhErrorKind::BadNumber {
                    what: "a channel value",
                    found: token.to_owned(),
                },
            });
        }
    }
    if frames_read != frame_count {
        return Err(BvhError {
            line: last_line,
            kind: BvhErrorKind::FrameCount {
                expected: frame_count,
                found: frames_read,
            },
        });
    }
    Ok(BvhFile {
        joints,
        frame_count,
        frame_time_s,
        motion,
    })
}

/// Reads a joint's block after its `ROOT`/`JOINT` keyword, then its children, recursively.
fn parse_joint(
    lexer: &mut Lexer<'_>,
    keyword_line: u32,
    parent: Option<usize>,
    joints: &mut Vec<BvhJoint>,
    channel_total: &mut usize,
) -> Result<(), BvhError> {
    let keyword = if parent.is_some() { "JOINT" } else { "ROOT" };
    let name = lexer.rest_of_line().trim();
    // Some writers put the opening brace on the name line.
    let (name, brace_on_name_line) = match name.strip_suffix('{') {
        Some(name) => (name.trim_end(), true),
        None => (name, false),
    };
    if name.is_empty() {
        return Err(BvhError {
            line: keyword_line,
            kind: BvhErrorKind::MissingName(keyword),
        });
    }
    if !brace_on_name_line {
        lexer.expect_keyword("{")?;
    }
    lexer.expect_keyword("OFFSET")?;
    let offset = lexer.vec3("an OFFSET value")?;
    let index = joints.len();
    joints.push(BvhJoint {
        name: name.to_owned(),
        parent,
        offset,
        channels: Vec::new(),
        first_channel: *channel_total,
        end_site: None,
    });
    loop {
        let (line, token) = lexer.expect_token("CHANNELS, JOINT, End Site or }")?;
        match token {
            "CHANNELS" => {
                let (count_line, count) = lexer.expect_token("the channel count")?;
                let declared: usize = count.parse().map_err(|_not_a_count| BvhError {
                    line: count_line,
                    kind: BvhErrorKind::BadNumber {
                        what: "the channel count",
                        found: count.to_owned(),
                    },
                })?;
                let mut channels = Vec::with_capacity(declared.min(6));
                for (channel_line, channel) in lexer.tokens_on_line(count_line) {
                    channels.push(Channel::parse(channel).ok_or_else(|| BvhError {
                        line: channel_line,
                        kind: BvhErrorKind::UnknownChannel(channel.to_owned()),
                    })?);
                }
                if channels.len() != declared {
                    return Err(BvhError {
                        line: count_line,
                        kind: BvhErrorKind::ChannelCount {
                            joint: name.to_owned(),
                            declared,
                            listed: channels.len(),
                        },
                    });
                }
                let joint = &mut joints[index];
                joint.first_channel = *channel_total;
                *channel_total = channel_total.checked_add(declared).ok_or(BvhError {
                    line: count_line,
                    kind: BvhErrorKind::TooLarge {
                        frames: 0,
                        channels: usize::MAX,
                    },
                })?;
                joint.channels = channels;
            }
            "JOINT" => parse_joint(lexer, line, Some(index), joints, channel_total)?,
            "End" => {
                // "End Site" (the second word is not checked: some writers vary its case).
                lexer.rest_of_line();
                lexer.expect_keyword("{")?;
                lexer.expect_keyword("OFFSET")?;
                let end = lexer.vec3("an End Site OFFSET value")?;
                lexer.expect_keyword("}")?;
                if joints[index].end_site.is_some() {
                    return Err(BvhError {
                        line,
                        kind: BvhErrorKind::DuplicateEndSite(name.to_owned()),
                    });
                }
                joints[index].end_site = Some(end);
            }
            "}" => return Ok(()),
            other => {
                return Err(BvhError {
                    line,
                    kind: unexpected("CHANNELS, JOINT, End Site or }", other),
                });
            }
        }
    }
}

fn unexpected(expected: &'static str, found: &str) -> BvhErrorKind {
    BvhErrorKind::UnexpectedToken {
        expected,
        found: found.to_owned(),
    }
}

/// Parses a finite decimal number (optionally with exponent). Rejects `nan`, `inf`, `infinity`,
/// hex and anything that overflows to infinity.
fn parse_finite(token: &str) -> Option<f32> {
    if !is_decimal(token) {
        return None;
    }
    token.parse::<f32>().ok().filter(|v| v.is_finite())
}

/// Powers of ten that f64 holds exactly.
const EXACT_POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// [`parse_finite`] with a fast path for the plain decimals that fill motion sections
/// (`-103.167999`): digits gathered into an integer, divided by an exact power of ten in double
/// precision (correctly rounded, Clinger's fast path), then rounded to f32. Rounding twice can
/// only differ from rounding once when the double lands exactly on an f32 midpoint; those, and
/// exponents or long mantissas, take the standard parser, so results are identical to it.
fn parse_value(token: &str) -> Option<f32> {
    let bytes = token.as_bytes();
    let (negative, digits) = match bytes.first() {
        Some(b'-') => (true, &bytes[1..]),
        Some(b'+') => (false, &bytes[1..]),
        _ => (false, bytes),
    };
    let (mut mantissa, mut count, mut fraction_digits, mut dot) = (0u64, 0u32, 0usize, false);
    for &b in digits {
        match b {
            b'0'..=b'9' if count < 19 => {
                mantissa = mantissa * 10 + u64::from(b - b'0');
                count += 1;
                fraction_digits += usize::from(dot);
            }
            b'.' if !dot => dot = true,
            _ => return parse_finite(token),
        }
    }
    if count == 0 || mantissa > 1 << 53 {
        return parse_finite(token);
    }
    let Some(&scale) = EXACT_POWERS_OF_TEN.get(fraction_digits) else {
        return parse_finite(token);
    };
    let value = mantissa as f64 / scale;
    // An f64 whose 29 bits below f32 precision read 1000…0 is an f32 midpoint.
    if value != 0.0 && value.to_bits() & ((1 << 29) - 1) == 1 << 28 {
        return parse_finite(token);
    }
    let value = value as f32;
    Some(if negative { -value } else { value })
}

/// [`parse_finite`] in double precision (for the frame time, whose digits set the frame rate).
fn parse_finite_f64(token: &str) -> Option<f64> {
    if !is_decimal(token) {
        return None;
    }
    token.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Whether the token uses only the characters of a decimal number with exponent.
fn is_decimal(token: &str) -> bool {
    token
        .bytes()
        .all(|b| b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E'))
}

/// A cursor over BVH text that tracks 1-based line numbers.
struct Lexer<'a> {
    text: &'a str,
    pos: usize,
    line: u32,
    /// Line of the last token read: where a truncated file is reported.
    token_line: u32,
}

impl<'a> Lexer<'a> {
    fn new(text: &'a str) -> Self {
        // A UTF-8 byte order mark is not part of the first keyword.
        let pos = if text.starts_with('\u{feff}') { 3 } else { 0 };
        Self {
            text,
            pos,
            line: 1,
            token_line: 1,
        }
    }

    fn remaining(&self) -> usize {
        self.text.len() - self.pos
    }

    /// An error at the last token read (for running out of tokens).
    fn error(&self, kind: BvhErrorKind) -> BvhError {
        BvhError {
            line: self.token_line,
            kind,
        }
    }

    /// Skips whitespace (counting newlines) and returns the next token with its line.
    fn token(&mut self) -> Option<(u32, &'a str)> {
        let bytes = self.text.as_bytes();
        while let Some(&b) = bytes.get(self.pos) {
            if b == b'\n' {
                self.line = self.line.saturating_add(1);
            } else if !b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while bytes
            .get(self.pos)
            .is_some_and(|b| !b.is_ascii_whitespace())
        {
            self.pos += 1;
        }
        if self.pos == start {
            return None;
        }
        self.token_line = self.line;
        Some((self.line, &self.text[start..self.pos]))
    }

    fn expect_token(&mut self, expected: &'static str) -> Result<(u32, &'a str), BvhError> {
        self.token()
            .ok_or_else(|| self.error(BvhErrorKind::UnexpectedEof { expected }))
    }

    fn expect_keyword(&mut self, keyword: &'static str) -> Result<u32, BvhError> {
        let (line, token) = self.expect_token(keyword)?;
        if token.eq_ignore_ascii_case(keyword) {
            Ok(line)
        } else {
            Err(BvhError {
                line,
                kind: unexpected(keyword, token),
            })
        }
    }

    fn number(&mut self, what: &'static str) -> Result<f32, BvhError> {
        let (line, token) = self.expect_token(what)?;
        parse_finite(token).ok_or_else(|| BvhError {
            line,
            kind: BvhErrorKind::BadNumber {
                what,
                found: token.to_owned(),
            },
        })
    }

    fn vec3(&mut self, what: &'static str) -> Result<Vec3, BvhError> {
        Ok(Vec3::new(
            self.number(what)?,
            self.number(what)?,
            self.number(what)?,
        ))
    }

    /// The rest of the current line (without its line break); the cursor moves to the break.
    fn rest_of_line(&mut self) -> &'a str {
        let start = self.pos;
        let end = self.text[start..]
            .find('\n')
            .map_or(self.text.len(), |i| start + i);
        self.pos = end;
        self.text[start..end].trim_end_matches('\r')
    }

    /// The remaining tokens of the line on which the last token was read.
    fn tokens_on_line(&mut self, line: u32) -> impl Iterator<Item = (u32, &'a str)> + use<'a> {
        self.rest_of_line()
            .split_ascii_whitespace()
            .map(move |token| (line, token))
    }

    /// Fails unless only whitespace is left on the current line.
    fn expect_end_of_line(&mut self) -> Result<(), BvhError> {
        let line = self.line;
        match self.rest_of_line().split_ascii_whitespace().next() {
            None => Ok(()),
            Some(token) => Err(BvhError {
                line,
                kind: unexpected("end of line", token),
            }),
        }
    }

    /// The lines after the cursor's line, numbered.
    fn remaining_lines(&self) -> impl Iterator<Item = (u32, &'a str)> + use<'a> {
        let rest = &self.text[self.pos..];
        // The cursor sits on a line break (or the end), so the first split piece is empty.
        let first = self.line;
        rest.split('\n')
            .skip(1)
            .zip(1u32..)
            .map(move |(line, i)| (first.saturating_add(i), line))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "HIERARCHY\r\nROOT Hips\r\n{\r\n\tOFFSET 0 0 0\r\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n\tJOINT Left Leg\r\n\t{\r\n\t\tOFFSET 1e-1 -4.5E+1 0\r\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\r\n\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 -1 0\r\n\t\t}\r\n\t}\r\n}\r\nMOTION\r\nFrames: 2\r\nFrame Time: 0.0333333\r\n1 2 3 4 5 6 7 8 9\r\n-1 -2 -3 -4 -5 -6 -7 -8 -9\r\n\r\n";

    #[test]
    fn parses_crlf_tabs_names_with_spaces_and_exponents() {
        let file = parse(SMALL).unwrap();
        assert_eq!(file.joints.len(), 2);
        let leg = &file.joints[1];
        assert_eq!(leg.name, "Left Leg");
        assert_eq!(leg.parent, Some(0));
        assert_eq!(leg.offset, Vec3::new(0.1, -45.0, 0.0));
        assert_eq!(leg.first_channel, 6);
        assert_eq!(leg.end_site, Some(Vec3::new(0.0, -1.0, 0.0)));
        assert_eq!(file.joints[0].channels[3], Channel::Zrotation);
        assert_eq!(file.frame_count, 2);
        assert_eq!(file.channel_count(), 9);
        assert_eq!(file.frame(1).unwrap()[8], -9.0);
        assert!(file.frame(2).is_none());
        assert!((file.fps() - 30.0).abs() < 1e-3);
    }

    #[test]
    fn reports_the_line_of_a_short_frame() {
        let text = SMALL.replace("-1 -2 -3 -4 -5 -6 -7 -8 -9", "-1 -2 -3 -4 -5 -6 -7 -8");
        let err = parse(&text).unwrap_err();
        assert_eq!(err.to_string(), "line 20: expected 9 values, found 8");
        let text = SMALL.replace("-7 -8 -9", "-7 nan -9");
        let err = parse(&text).unwrap_err();
        assert_eq!(err.line, 20);
        assert!(matches!(err.kind, BvhErrorKind::BadNumber { .. }), "{err}");
    }

    #[test]
    fn the_fast_path_agrees_with_the_standard_parser() {
        use rand::{Rng as _, SeedableRng as _};
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut tokens: Vec<String> = [
            "0",
            "-0",
            "+7",
            "-0.000000",
            "120",
            ".0083333",
            "-103.167999",
            "16777217",
            "0.1",
            "3.4028235e38",
            "1e-45",
            "9007199254740993",
            "123456789012345678901",
            "0.30000001192092896",
            "1.00000005960464477539062",
        ]
        .map(str::to_owned)
        .to_vec();
        for _ in 0..20_000 {
            let digits = rng.random_range(1..12);
            let value: f64 = rng.random_range(-1000.0..1000.0);
            tokens.push(format!("{value:.digits$}"));
            tokens.push(format!("{}", rng.random::<f32>() * 360.0 - 180.0));
        }
        for token in &tokens {
            let expected = token.parse::<f32>().ok().filter(|v| v.is_finite());
            let fast = parse_value(token);
            assert_eq!(
                fast.map(f32::to_bits),
                expected.map(f32::to_bits),
                "{token}"
            );
        }
    }

    #[test]
    fn rejects_non_finite_tokens() {
        for token in [
            "nan", "NaN", "inf", "-inf", "infinity", "1e99", "0x10", "1,5", "",
        ] {
            assert_eq!(parse_finite(token), None, "{token:?}");
        }
        assert_eq!(parse_finite("-.5e1"), Some(-5.0));
        for token in [
            "nan", "-inf", "1e99", "1,5", "", "-", ".", "1.2.3", "--1", "0x1",
        ] {
            assert_eq!(parse_value(token), None, "{token:?}");
        }
        assert_eq!(parse_finite(".0083333"), Some(0.008_333_3));
    }
}
