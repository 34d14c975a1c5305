#!/usr/bin/env bash
# The whole test suite: system packages, formatting, lints, layering, tests.
# Usage: bash packaging/test.sh   (what .ci/run and the README call)
set -euo pipefail
cd "$(dirname "$0")/.."

# Prints "module sibling" for every use of a sibling module by a module of the folder `$1` (a
# file `x.rs` or a folder `x/` is one module; the folder's mod.rs, test-only modules and inline
# `mod tests` are left out, as are doc comments).
sibling_imports() {
  local dir=$1 folder
  folder=$(basename "$dir")
  perl -e '
    use strict; use warnings;
    my ($dir, $folder) = @ARGV;
    opendir(my $dh, $dir) or die "$dir: $!";
    my %sibling = map { (my $m = $_) =~ s/\.rs$//; ($m => 1) } grep { !/^\./ && (/\.rs$/ || -d "$dir/$_") } readdir $dh;
    delete $sibling{mod};
    open(my $root, "<", "$dir/mod.rs") or die "$dir/mod.rs: $!";
    my $text = do { local $/; <$root> };
    delete $sibling{$1} while $text =~ /#\[cfg\(test\)\]\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+(\w+);/g;
    for my $module (sort keys %sibling) {
      my @files = -d "$dir/$module" ? glob("$dir/$module/*.rs") : ("$dir/$module.rs");
      for my $file (@files) {
        # How this file names its folder: `super::` one level down, `super::super::` two.
        my $up = ($file =~ m{/$module/(?!mod\.rs$)[^/]+$}) ? "super::super::" : "super::";
        open(my $fh, "<", $file) or die "$file: $!";
        my $src = do { local $/; <$fh> };
        $src =~ s/^\s*(?:pub(?:\([^)]*\))?\s+)?mod tests \{.*//ms;
        $src =~ s{//[^\n]*}{}g;
        # Mark every path into the folder with "@" (a lone `super::`, not the tail of `super::super::`).
        $src =~ s/(?<!super::)\Q$up\E/\@/g;
        $src =~ s/crate::\Q$folder\E::/\@/g;
        my %used;
        while ($src =~ /\@(?:(\w+)|\{)/g) {
          if (defined $1) { $used{$1} = 1; next; }
          # A group: the first name of each top-level item.
          my ($depth, $item, $pos) = (1, "", pos($src));
          my @names;
          while ($depth > 0 && $pos < length $src) {
            my $c = substr($src, $pos++, 1);
            if ($c eq "{") { $depth++; } elsif ($c eq "}") { $depth--; }
            if ($depth == 1 && $c eq ",") { push @names, $item; $item = ""; next; }
            $item .= $c if $depth == 1 && $c ne "}";
          }
          push @names, $item;
          for (@names) { $used{$1} = 1 if /^\s*(\w+)/; }
        }
        print "$module $_\n" for grep { $sibling{$_} && $_ ne $module } sort keys %used;
      }
    }
  ' "$dir" "$folder"
}

bash packaging/install-deps.sh
# Builds persist outside the clone so a second run is incremental.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/choreo/target}"
# Mesa's Wayland WSI complains without a runtime dir; the tests need no display at all.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"

echo "== cargo fmt"
cargo fmt --all -- --check
echo "== cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== layering: choreo_core has no GUI dependency"
if cargo tree -p choreo_core -e normal --locked | grep -E '^\S*[ │├└─]*(egui|eframe|wgpu|winit) ' ; then
  echo "choreo_core must not depend on egui, eframe, wgpu or winit" >&2
  exit 1
fi
echo "== layering: no import cycle among the modules of search/ and synth/"
for dir in core/src/search core/src/synth; do
  # tsort fails, naming the modules, when the imports have a cycle.
  if ! sibling_imports "$dir" | tsort >/dev/null; then
    echo "$dir: its modules import each other in a cycle (see the tsort lines above)" >&2
    exit 1
  fi
done
echo "== unused dependencies (cargo machete)"
# 0.10 uses a library feature still unstable in Rust 1.95; 0.9.2 builds in about 2.5 minutes, once.
if ! cargo machete --version >/dev/null 2>&1; then
  cargo install --locked cargo-machete --version 0.9.2
fi
cargo machete
echo "== cargo test"
cargo test --workspace --locked
