//! The safe API against the playback library: the same C ABI as the libfreenect2 shim, fed
//! with simulated scenes written by `freenect2::playback`.
// They replay folders, which only the playback build can; the libfreenect2 build is
// compile-checked instead (packaging/kinect2.md).
#![cfg(not(feature = "libfreenect2"))]

use std::path::Path;
use std::time::Duration;

use freenect2::playback::{
    PlaybackConfig, SimulatedDevice, SimulatedFailure, Unplug, ideal_calibration, write_color,
    write_config, write_depth, write_ir,
};
use freenect2::{
    ColorFrame, DepthFrame, Error, FrameStamp, Freenect2, IrFrame, Kinect2Source, OpenOptions,
    Pipeline, PipelineChoice, SensorState, SourcePoll, Streams, pair_by_timestamp,
};

const DEPTH_SIZE_PX: [u32; 2] = [512, 424];
/// Small colour frames keep the folders small where colour geometry does not matter.
const SMALL_COLOR_SIZE_PX: [u32; 2] = [64, 36];
/// 30 Hz in 0.125 ms ticks, as a Kinect v2 counts.
const FRAME_TICKS: u32 = 267;

fn device(serial: &str, unplug: Option<Unplug>) -> SimulatedDevice {
    SimulatedDevice {
        serial: serial.to_owned(),
        calibration: ideal_calibration(52.0),
        unplug,
    }
}

fn config(devices: Vec<SimulatedDevice>) -> PlaybackConfig {
    PlaybackConfig {
        devices,
        pipelines: vec![Pipeline::Cpu],
        failure: None,
    }
}

/// A floor-to-wall ramp: depth grows with the row, and the frame number shifts it, so every
/// frame and pixel is distinguishable. Column 0 has no measurement.
fn depth_frame(frame: u32, stamp: FrameStamp) -> DepthFrame {
    let [width_px, height_px] = DEPTH_SIZE_PX;
    let depth_mm = (0..height_px)
        .flat_map(|y| {
            (0..width_px).map(move |x| {
                if x == 0 {
                    0
                } else {
                    (1000 + 5 * y + frame) as u16
                }
            })
        })
        .collect();
    DepthFrame {
        width_px,
        height_px,
        depth_mm,
        stamp,
    }
}

fn ir_frame(frame: u32, stamp: FrameStamp) -> IrFrame {
    let [width_px, height_px] = DEPTH_SIZE_PX;
    IrFrame {
        width_px,
        height_px,
        amplitude: (0..width_px * height_px)
            .map(|i| (i * 7 + frame) as u16)
            .collect(),
        stamp,
    }
}

fn color_frame(frame: u32, size_px: [u32; 2], stamp: FrameStamp) -> ColorFrame {
    let [width_px, height_px] = size_px;
    let rgb8 = (0..width_px * height_px)
        .flat_map(|i| [(i % 251) as u8, frame as u8, 200])
        .collect();
    ColorFrame {
        width_px,
        height_px,
        rgb8,
        stamp,
    }
}

/// Writes `frames` frames of all three streams for `serial`, the device clock starting at
/// `start_ticks`.
fn write_frames(dir: &Path, serial: &str, frames: u32, start_ticks: u32) {
    for k in 0..frames {
        let stamp = FrameStamp {
            timestamp_ticks: start_ticks + k * FRAME_TICKS,
            sequence: k,
        };
        write_depth(dir, serial, k, &depth_frame(k, stamp)).expect("writing the playback folder");
        write_ir(dir, serial, k, &ir_frame(k, stamp)).expect("writing the playback folder");
        write_color(dir, serial, k, &color_frame(k, SMALL_COLOR_SIZE_PX, stamp))
            .expect("writing the playback folder");
    }
}

fn playback(config: &PlaybackConfig, frames: u32) -> (tempfile::TempDir, Freenect2) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    write_config(dir.path(), config).expect("writing the playback folder");
    for (i, device) in config.devices.iter().enumerate() {
        write_frames(dir.path(), &device.serial, frames, 10_000 * (i as u32 + 1));
    }
    let context = Freenect2::playback(dir.path()).expect("the playback folder opens");
    (dir, context)
}

const POLL: Duration = Duration::from_millis(1);

#[test]
fn lists_devices_by_serial_and_opens_one_or_all() {
    let serials = ["011054343347", "501249143542", "003456789012"];
    let (_dir, context) = playback(
        &config(serials.iter().map(|s| device(s, None)).collect()),
        1,
    );
    assert_eq!(Freenect2::backend(), "playback");
    assert_eq!(context.devices().unwrap(), serials);

    let one = context.open(serials[1], &OpenOptions::default()).unwrap();
    assert_eq!(one.serial(), serials[1]);
    drop(one);

    let all = context.open_all(&OpenOptions::default()).unwrap();
    let opened: Vec<&str> = all.iter().map(|d| d.serial()).collect();
    assert_eq!(opened, serials);

    let Err(Error::NoDevice { detail }) = context.open("999", &OpenOptions::default()) else {
        panic!("an unknown serial opened");
    };
    assert!(
        detail.contains("999") && detail.contains(serials[0]),
        "{detail}"
    );
}

#[test]
fn the_fastest_available_pipeline_is_chosen_and_a_missing_one_is_named() {
    let mut config = config(vec![device("A1", None)]);
    config.pipelines = vec![Pipeline::Cpu, Pipeline::OpenGl];
    let (_dir, context) = playback(&config, 1);
    assert_eq!(context.pipelines(), [Pipeline::OpenGl, Pipeline::Cpu]);

    let fastest = context.open("A1", &OpenOptions::default()).unwrap();
    assert_eq!(fastest.pipeline(), Pipeline::OpenGl);
    drop(fastest);

    let cuda = OpenOptions {
        pipeline: PipelineChoice::Only(Pipeline::Cuda),
        ..OpenOptions::default()
    };
    let Err(error) = context.open("A1", &cuda) else {
        panic!("CUDA opened without being offered");
    };
    let message = error.to_string();
    assert!(
        message.contains("CUDA") && message.contains("OpenGL, CPU"),
        "{message}"
    );

    let cpu = OpenOptions {
        pipeline: PipelineChoice::Only(Pipeline::Cpu),
        ..OpenOptions::default()
    };
    assert_eq!(context.open("A1", &cpu).unwrap().pipeline(), Pipeline::Cpu);
}

#[test]
fn frames_stream_with_device_timestamps_and_sequence_numbers() {
    let (_dir, context) = playback(&config(vec![device("S1", None)]), 4);
    let mut device = context.open("S1", &OpenOptions::default()).unwrap();
    for k in 0..4 {
        let frames = device.wait_frames(POLL).unwrap().expect("a frame");
        let stamp = FrameStamp {
            timestamp_ticks: 10_000 + k * FRAME_TICKS,
            sequence: k,
        };
        assert_eq!(frames.depth, Some(depth_frame(k, stamp)));
        assert_eq!(frames.ir, Some(ir_frame(k, stamp)));
        assert_eq!(
            frames.color,
            Some(color_frame(k, SMALL_COLOR_SIZE_PX, stamp))
        );
        let depth = frames.depth.unwrap();
        assert!(
            (depth.stamp.timestamp_s() - (10_000 + k * FRAME_TICKS) as f64 / 8000.0).abs() < 1e-12
        );
    }
    // The recording is over: waits time out.
    assert!(device.wait_frames(POLL).unwrap().is_none());
}

#[test]
fn only_the_streams_opened_are_delivered() {
    let (_dir, context) = playback(&config(vec![device("S1", None)]), 1);
    let options = OpenOptions {
        streams: Streams::DEPTH,
        ..OpenOptions::default()
    };
    let mut device = context.open("S1", &options).unwrap();
    let frames = device.wait_frames(POLL).unwrap().unwrap();
    assert!(frames.depth.is_some());
    assert!(frames.color.is_none() && frames.ir.is_none());
}

/// Where an ideal camera pair (no distortion, colour camera `baseline_mm` to the right)
/// projects the depth pixel (x, y) seeing a surface at `depth_mm`: two pinhole projections,
/// computed independently of the registration polynomial.
fn pinhole_color_px(x_px: f32, y_px: f32, depth_mm: f32, baseline_mm: f32) -> [f32; 2] {
    let (fx_d, fy_d, cx_d, cy_d) = (365.5, 365.5, 254.9, 205.4);
    let (fx_c, fy_c, cx_c, cy_c) = (1081.37, 1081.37, 959.5, 539.5);
    let point_in_depth_mm = [
        (x_px - cx_d) / fx_d * depth_mm,
        (y_px - cy_d) / fy_d * depth_mm,
        depth_mm,
    ];
    let point_in_color_mm = [
        point_in_depth_mm[0] - baseline_mm,
        point_in_depth_mm[1],
        point_in_depth_mm[2],
    ];
    [
        fx_c * point_in_color_mm[0] / point_in_color_mm[2] + cx_c,
        fy_c * point_in_color_mm[1] / point_in_color_mm[2] + cy_c,
    ]
}

#[test]
fn registration_maps_a_depth_pixel_to_the_colour_pixel_of_a_known_calibration() {
    let baseline_mm = 52.0;
    let dir = tempfile::tempdir().unwrap();
    let config = config(vec![device("R1", None)]);
    write_config(dir.path(), &config).unwrap();
    // A wall at 1500 mm, and a colour image black but for a red 5x5 square where the depth
    // pixel (300, 200) should land.
    let stamp = FrameStamp {
        timestamp_ticks: 1,
        sequence: 0,
    };
    let [width_px, height_px] = DEPTH_SIZE_PX;
    let wall = DepthFrame {
        width_px,
        height_px,
        depth_mm: vec![1500; (width_px * height_px) as usize],
        stamp,
    };
    let [red_x, red_y] =
        pinhole_color_px(300.0, 200.0, 1500.0, baseline_mm).map(|v| v.round() as i64);
    let mut color = ColorFrame {
        width_px: 1920,
        height_px: 1080,
        rgb8: vec![0; 1920 * 1080 * 3],
        stamp,
    };
    for y in red_y - 2..=red_y + 2 {
        for x in red_x - 2..=red_x + 2 {
            let i = 3 * (y as usize * 1920 + x as usize);
            color.rgb8[i] = 255;
        }
    }
    write_depth(dir.path(), "R1", 0, &wall).unwrap();
    write_color(dir.path(), "R1", 0, &color).unwrap();

    let context = Freenect2::playback(dir.path()).unwrap();
    let options = OpenOptions {
        streams: Streams {
            color: true,
            depth: true,
            ir: false,
        },
        ..OpenOptions::default()
    };
    let mut device = context.open("R1", &options).unwrap();
    assert_eq!(*device.calibration(), ideal_calibration(baseline_mm));
    let registration = device.registration();
    for (x, y, depth_mm) in [
        (300.0, 200.0, 1500.0),
        (10.0, 400.0, 800.0),
        (500.0, 20.0, 4000.0),
        (254.9, 205.4, 2000.0),
    ] {
        let expected = pinhole_color_px(x, y, depth_mm, baseline_mm);
        let actual = registration.color_from_depth([x, y], depth_mm);
        // f32 arithmetic through the polynomial: well under a tenth of a colour pixel.
        assert!(
            (actual[0] - expected[0]).abs() < 0.05 && (actual[1] - expected[1]).abs() < 0.05,
            "({x}, {y}) at {depth_mm} mm: {actual:?} vs {expected:?}"
        );
    }

    let frames = device.wait_frames(POLL).unwrap().unwrap();
    let registered = registration.register(&frames.depth.unwrap(), &frames.color.unwrap());
    let rgb_at = |x: usize, y: usize| {
        let i = 3 * (y * 512 + x);
        [
            registered.rgb8[i],
            registered.rgb8[i + 1],
            registered.rgb8[i + 2],
        ]
    };
    assert_eq!(rgb_at(300, 200), [255, 0, 0]);
    assert_eq!(rgb_at(310, 200), [0, 0, 0]);
    assert_eq!(registered.depth_mm[200 * 512 + 300], 1500);
}

#[test]
fn frames_of_several_kinects_pair_by_timestamp_with_the_skew_reported() {
    let dir = tempfile::tempdir().unwrap();
    write_config(
        dir.path(),
        &config(vec![device("K1", None), device("K2", None)]),
    )
    .unwrap();
    // The simulation starts both clocks together; K2's frames come 7 ms (56 ticks) after K1's,
    // and K2 misses its frame 5.
    write_frames(dir.path(), "K1", 10, 80_000);
    for k in 0..9 {
        let frame = if k < 5 { k } else { k + 1 };
        let stamp = FrameStamp {
            timestamp_ticks: 80_000 + 56 + frame * FRAME_TICKS,
            sequence: k,
        };
        write_depth(dir.path(), "K2", k, &depth_frame(frame, stamp)).unwrap();
        write_ir(dir.path(), "K2", k, &ir_frame(frame, stamp)).unwrap();
        write_color(
            dir.path(),
            "K2",
            k,
            &color_frame(frame, SMALL_COLOR_SIZE_PX, stamp),
        )
        .unwrap();
    }
    let context = Freenect2::playback(dir.path()).unwrap();
    let mut sources = Kinect2Source::open_all(&context, &OpenOptions::default()).unwrap();
    let timelines_s: Vec<Vec<f64>> = sources
        .iter_mut()
        .map(|source| {
            let mut timeline_s = Vec::new();
            while let SourcePoll::Frames(frames) = source.poll(POLL).unwrap() {
                timeline_s.push(frames.frames.depth.unwrap().stamp.timestamp_s());
            }
            timeline_s
        })
        .collect();
    assert_eq!(timelines_s[0].len(), 10);
    assert_eq!(timelines_s[1].len(), 9);
    let timelines: Vec<&[f64]> = timelines_s.iter().map(Vec::as_slice).collect();
    let tuples = pair_by_timestamp(&timelines, 0.012);
    assert_eq!(tuples.len(), 9);
    assert!(tuples.iter().all(|t| t.frame_index[0] != 5));
    for tuple in &tuples {
        assert!((tuple.skew_s - 56.0 / 8000.0).abs() < 1e-9, "{tuple:?}");
    }
}

#[test]
fn an_unplugged_kinect_is_reported_lost_and_resumes_when_it_returns() {
    let unplug = Unplug {
        at_frame: 3,
        absent_scans: 2,
    };
    let (_dir, context) = playback(
        &config(vec![device("U1", Some(unplug)), device("U2", None)]),
        6,
    );
    let mut source = Kinect2Source::open(&context, "U1", &OpenOptions::default()).unwrap();
    let mut other = Kinect2Source::open(&context, "U2", &OpenOptions::default()).unwrap();
    let mut events = Vec::new();
    let mut sequences = Vec::new();
    for _ in 0..12 {
        let event = match source.poll(POLL).unwrap() {
            SourcePoll::Frames(frames) => {
                sequences.push(frames.frames.depth.unwrap().stamp.sequence);
                "frames"
            }
            SourcePoll::Idle => "idle",
            SourcePoll::Lost => {
                assert_eq!(source.state(), SensorState::Lost);
                // The other Kinect streams on (a wait does not scan, so the count of scans
                // the simulated unplug lasts is not disturbed).
                assert!(matches!(other.poll(POLL).unwrap(), SourcePoll::Frames(_)));
                "lost"
            }
            SourcePoll::Returned => {
                assert_eq!(source.state(), SensorState::Streaming);
                "returned"
            }
        };
        events.push(event);
    }
    assert_eq!(
        events,
        [
            "frames", "frames", "frames", "lost", "lost", "returned", "frames", "frames", "frames",
            "idle", "idle", "idle"
        ]
    );
    assert_eq!(sequences, [0, 1, 2, 3, 4, 5]);
}

#[test]
fn dropping_a_device_closes_it_and_the_context_outlives_its_devices() {
    let (_dir, context) = playback(&config(vec![device("D1", None)]), 3);
    let mut device = context.open("D1", &OpenOptions::default()).unwrap();
    // The playback library, like a real Kinect, refuses a second open of a device in use.
    assert!(matches!(
        context.open("D1", &OpenOptions::default()),
        Err(Error::Backend { .. })
    ));
    assert!(device.wait_frames(POLL).unwrap().is_some());
    drop(device);
    // Closed: it opens again and plays on.
    let mut device = context.open("D1", &OpenOptions::default()).unwrap();
    // The device keeps the context alive after the last handle to it is gone.
    drop(context);
    let frames = device.wait_frames(POLL).unwrap().unwrap();
    assert_eq!(frames.depth.unwrap().stamp.sequence, 1);
    drop(device);
}

fn failing(failure: SimulatedFailure) -> (tempfile::TempDir, Result<Freenect2, Error>) {
    let mut config = config(vec![device("F1", None)]);
    config.failure = Some(failure);
    let dir = tempfile::tempdir().expect("a temporary folder");
    write_config(dir.path(), &config).expect("writing the playback folder");
    let context = Freenect2::playback(dir.path());
    (dir, context)
}

#[test]
fn errors_say_what_is_missing() {
    let (_dir, missing) = failing(SimulatedFailure::LibraryMissing);
    let Err(error) = missing else {
        panic!("a context without the library");
    };
    assert!(matches!(error, Error::LibraryMissing { .. }));
    assert!(error.to_string().contains("--features kinect2"), "{error}");

    let (_dir, permission) = failing(SimulatedFailure::Permission);
    let error = permission.unwrap().devices().unwrap_err();
    assert!(matches!(error, Error::Permission { .. }));
    assert!(error.to_string().contains("90-kinect2.rules"), "{error}");

    let (_dir, bandwidth) = failing(SimulatedFailure::UsbBandwidth);
    let Err(error) = bandwidth.unwrap().open("F1", &OpenOptions::default()) else {
        panic!("opened without bandwidth");
    };
    assert!(matches!(error, Error::UsbBandwidth { .. }));
    assert!(error.to_string().contains("usbfs_memory_mb"), "{error}");

    let (_dir, controller) = failing(SimulatedFailure::UsbController);
    let Err(error) = controller.unwrap().open("F1", &OpenOptions::default()) else {
        panic!("opened on a USB 2 port");
    };
    assert!(matches!(error, Error::UsbController { .. }));
    assert!(error.to_string().contains("USB 3"), "{error}");

    let Err(error) = Freenect2::playback(Path::new("/nonexistent/playback")) else {
        panic!("a missing folder opened");
    };
    assert!(
        error
            .to_string()
            .contains("/nonexistent/playback/playback.txt"),
        "{error}"
    );
}

#[test]
fn without_a_playback_folder_the_default_context_says_libfreenect2_is_missing() {
    if std::env::var_os("CHOREO_KINECT2_PLAYBACK").is_some() {
        return;
    }
    let Err(error) = Freenect2::new() else {
        panic!("a default context in the playback build");
    };
    assert!(matches!(error, Error::LibraryMissing { .. }), "{error}");
}
