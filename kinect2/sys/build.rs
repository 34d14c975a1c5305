//! Compiles the backend behind `shim/choreo_freenect2.h`: the libfreenect2 shim with the
//! `libfreenect2` feature, else the playback library.

fn main() {
    println!("cargo:rerun-if-changed=shim/choreo_freenect2.h");
    #[cfg(feature = "libfreenect2")]
    build_shim();
    #[cfg(not(feature = "libfreenect2"))]
    build_playback();
}

#[cfg(feature = "libfreenect2")]
fn build_shim() {
    println!("cargo:rerun-if-changed=shim/choreo_freenect2.cpp");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");
    let library = match pkg_config::Config::new()
        .atleast_version("0.2")
        .probe("freenect2")
    {
        Ok(library) => library,
        Err(error) => {
            // A build error is the earliest place to say what is missing and where to get it.
            eprintln!(
                "error: the `libfreenect2` feature (choreo's `kinect2`) needs libfreenect2 >= 0.2, \
                 found with `pkg-config freenect2`; it is not packaged by Debian: build it from \
                 https://github.com/OpenKinect/libfreenect2 as packaging/kinect2.md says, and set \
                 PKG_CONFIG_PATH to its lib/pkgconfig.\n{error}"
            );
            std::process::exit(1);
        }
    };
    let mut build = cc::Build::new();
    build
        .cpp(true)
        .std("c++14")
        .include("shim")
        .file("shim/choreo_freenect2.cpp");
    for path in &library.include_paths {
        build.include(path);
    }
    // pkg-config has already told cargo to link libfreenect2 and cc to link libstdc++.
    build.compile("choreo_freenect2");
}

#[cfg(not(feature = "libfreenect2"))]
fn build_playback() {
    println!("cargo:rerun-if-changed=playback/choreo_freenect2_playback.c");
    cc::Build::new()
        .std("c11")
        .include("shim")
        .file("playback/choreo_freenect2_playback.c")
        .compile("choreo_freenect2");
}
