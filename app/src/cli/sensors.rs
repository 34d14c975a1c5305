//! `choreo sensors`: the depth sensors this build can use.
//!
//! Kinect v2 support is optional, behind cargo features, because it needs libfreenect2, which
//! Debian does not package: `kinect2` links it (through the `freenect2` crate), and
//! `kinect2-playback` builds the same code over the playback library, which replays the folder
//! named by `CHOREO_KINECT2_PLAYBACK` (tests and demos without a Kinect). Without either the
//! command says how to get support.

use std::io::Write;

use clap::Subcommand;

use super::Cli;

/// The `choreo sensors` commands.
#[derive(Debug, Subcommand)]
pub enum SensorsCommand {
    /// List the Kinect v2 sensors connected, or say why none can be used.
    List,
}

/// Runs a `choreo sensors` command.
pub fn run(_cli: &Cli, command: &SensorsCommand, out: &mut dyn Write) -> anyhow::Result<()> {
    match command {
        SensorsCommand::List => list(out),
    }
}

#[cfg(any(feature = "kinect2", feature = "kinect2-playback"))]
fn list(out: &mut dyn Write) -> anyhow::Result<()> {
    use freenect2::Freenect2;

    let backend = Freenect2::backend();
    let scan = Freenect2::new().and_then(|context| {
        let serials = context.devices()?;
        Ok((context.pipelines(), serials))
    });
    // Not being able to use a sensor is the answer to the question, not a failure of it.
    let (pipelines, serials) = match scan {
        Ok(found) => found,
        Err(error) => {
            writeln!(
                out,
                "Kinect v2 through {backend}: none can be used: {error}"
            )?;
            return Ok(());
        }
    };
    let pipelines: Vec<&str> = pipelines.iter().map(|p| p.name()).collect();
    writeln!(
        out,
        "Kinect v2 through {backend} (packet pipelines: {})",
        pipelines.join(", ")
    )?;
    if serials.is_empty() {
        writeln!(
            out,
            "  none connected: a Kinect v2 needs its power supply and a USB 3 port \
             (packaging/kinect2.md)"
        )?;
    }
    for serial in serials {
        writeln!(out, "  {serial}")?;
    }
    Ok(())
}

#[cfg(not(any(feature = "kinect2", feature = "kinect2-playback")))]
fn list(out: &mut dyn Write) -> anyhow::Result<()> {
    writeln!(
        out,
        "built without Kinect v2 support: rebuild with --features kinect2\n  \
         (it needs libfreenect2 >= 0.2, which Debian does not package, installed where \
         `pkg-config freenect2` finds it: packaging/kinect2.md says how)"
    )?;
    Ok(())
}
