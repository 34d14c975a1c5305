//! `choreo sensors list` run as a real process: without Kinect support it says how to get it;
//! over the playback library (`--features kinect2-playback`) it lists simulated Kinects.

use std::process::{Command, Output};

fn choreo_sensors_list(playback_dir: Option<&std::path::Path>) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_choreo"));
    command.args(["sensors", "list"]);
    match playback_dir {
        Some(dir) => command.env("CHOREO_KINECT2_PLAYBACK", dir),
        None => command.env_remove("CHOREO_KINECT2_PLAYBACK"),
    };
    let output = command.output().expect("the choreo binary runs");
    assert!(
        output.status.success(),
        "exit {:?}\nstderr:\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

#[cfg(not(any(feature = "kinect2", feature = "kinect2-playback")))]
#[test]
fn without_kinect_support_it_says_how_to_build_it() {
    let text = stdout(&choreo_sensors_list(None));
    assert!(
        text.starts_with("built without Kinect v2 support: rebuild with --features kinect2"),
        "{text}"
    );
    assert!(text.contains("packaging/kinect2.md"), "{text}");
}

#[cfg(all(feature = "kinect2-playback", not(feature = "kinect2")))]
mod playback {
    use freenect2::Pipeline;
    use freenect2::playback::{
        PlaybackConfig, SimulatedDevice, SimulatedFailure, ideal_calibration, write_config,
    };

    use super::{choreo_sensors_list, stdout};

    fn folder(serials: &[&str], failure: Option<SimulatedFailure>) -> tempfile::TempDir {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let devices = serials
            .iter()
            .map(|serial| SimulatedDevice {
                serial: (*serial).to_owned(),
                calibration: ideal_calibration(52.0),
                unplug: None,
            })
            .collect();
        let config = PlaybackConfig {
            devices,
            pipelines: vec![Pipeline::Cpu, Pipeline::OpenCl],
            failure,
        };
        write_config(dir.path(), &config).expect("writing the playback folder");
        dir
    }

    #[test]
    fn it_lists_the_simulated_kinects_by_serial() {
        let dir = folder(&["011054343347", "501249143542"], None);
        let text = stdout(&choreo_sensors_list(Some(dir.path())));
        assert_eq!(
            text,
            "Kinect v2 through playback (packet pipelines: OpenCL, CPU)\n  011054343347\n  \
             501249143542\n"
        );
    }

    #[test]
    fn it_says_when_none_is_connected_and_why_none_can_be_used() {
        let empty = folder(&[], None);
        let text = stdout(&choreo_sensors_list(Some(empty.path())));
        assert!(text.contains("none connected"), "{text}");

        let denied = folder(&["011054343347"], Some(SimulatedFailure::Permission));
        let text = stdout(&choreo_sensors_list(Some(denied.path())));
        assert!(
            text.contains("none can be used") && text.contains("90-kinect2.rules"),
            "{text}"
        );

        let text = stdout(&choreo_sensors_list(None));
        assert!(text.contains("CHOREO_KINECT2_PLAYBACK"), "{text}");
    }
}

#[cfg(feature = "kinect2")]
#[test]
fn with_libfreenect2_it_reports_the_real_bus() {
    // Whatever is plugged in, the answer names libfreenect2 and never the playback library.
    let text = stdout(&choreo_sensors_list(None));
    assert!(text.starts_with("Kinect v2 through libfreenect2"), "{text}");
}
