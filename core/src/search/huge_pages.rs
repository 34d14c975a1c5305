//! Tables a query reads at scattered places, in memory the processor's TLB covers: an anonymous
//! mapping advised to use transparent huge pages (2 MiB on x86-64) where the system allows.
//!
//! A single-posture query of a 66 M-frame archive opens tens of thousands of blocks scattered over
//! its 2.7 GB window table. On 4 KiB pages each block is a TLB miss whose page walk misses the
//! caches as well; 2 MiB pages put the whole table within the TLB's reach.

use std::ops::{Deref, DerefMut};

use bytemuck::Pod;

/// A zeroed buffer of `T`, on huge pages where the system allows, else on ordinary ones.
pub(crate) struct HugeBuffer<T: Pod> {
    storage: Storage<T>,
}

enum Storage<T> {
    /// Large buffers: a mapping of exactly `len` values.
    Mapped { map: memmap2::MmapMut, len: usize },
    /// Small ones (a few huge pages would waste more than they save), or where mapping failed.
    Heap(Vec<T>),
}

impl<T: Pod> HugeBuffer<T> {
    /// Smallest buffer mapped on its own: a few huge pages.
    const MIN_MAPPED_BYTES: usize = 8 << 20;

    /// `len` zeroed values.
    pub(crate) fn zeroed(len: usize) -> Self {
        let bytes = len.saturating_mul(size_of::<T>());
        if bytes >= Self::MIN_MAPPED_BYTES {
            // Anonymous mappings are page-aligned and zero-filled.
            if let Ok(map) = memmap2::MmapMut::map_anon(bytes) {
                // Only advice: where the kernel has no transparent huge pages the buffer works the
                // same on ordinary pages, so the error is of no consequence.
                #[cfg(target_os = "linux")]
                let _ = map.advise(memmap2::Advice::HugePage);
                return Self {
                    storage: Storage::Mapped { map, len },
                };
            }
        }
        Self {
            storage: Storage::Heap(vec![T::zeroed(); len]),
        }
    }

    /// Whether the buffer is a mapping of its own (else an ordinary allocation).
    #[cfg(test)]
    fn is_mapped(&self) -> bool {
        matches!(self.storage, Storage::Mapped { .. })
    }
}

impl<T: Pod> Default for HugeBuffer<T> {
    fn default() -> Self {
        Self::zeroed(0)
    }
}

impl<T: Pod> Deref for HugeBuffer<T> {
    type Target = [T];

    fn deref(&self) -> &[T] {
        match &self.storage {
            Storage::Mapped { map, len } => &bytemuck::cast_slice(map)[..*len],
            Storage::Heap(values) => values,
        }
    }
}

impl<T: Pod> DerefMut for HugeBuffer<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        match &mut self.storage {
            Storage::Mapped { map, len } => &mut bytemuck::cast_slice_mut(map)[..*len],
            Storage::Heap(values) => values,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_and_large_buffers_start_zeroed_and_keep_what_is_written() {
        for len in [0, 1, 1000, HugeBuffer::<u16>::MIN_MAPPED_BYTES / 2 + 7] {
            let mut buffer = HugeBuffer::<u16>::zeroed(len);
            assert_eq!(buffer.len(), len);
            assert_eq!(
                buffer.is_mapped(),
                len * 2 >= HugeBuffer::<u16>::MIN_MAPPED_BYTES
            );
            assert!(buffer.iter().all(|&v| v == 0), "{len} values");
            for (k, v) in buffer.iter_mut().enumerate() {
                *v = (k % 65_521) as u16;
            }
            assert!(
                buffer
                    .iter()
                    .enumerate()
                    .all(|(k, &v)| v == (k % 65_521) as u16)
            );
        }
    }
}
