//! Linear rings: per-frame memory sub-allocated with alignment, for data that lives one frame
//! (the decomposed tetrahedra, their device-local copies, read-backs). A ring is a list of
//! blocks; an allocation that does not fit the current block moves on to the next one, or
//! adds a block — existing blocks are never reallocated, so memory handed out earlier in the
//! frame stays valid. When the frame context recycles (its fence signalled) the ring rewinds;
//! if the frame needed more than one block they are replaced by one block of the total size,
//! and a block far larger than recent frames needed is replaced by a smaller one. The
//! blocks no longer needed go to the deferred-destruction queue. Blocks are created only on
//! growth, never per frame (first writes to fresh memory are slow, DESIGN §5).

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::memory::Buffer;
use crate::gpu::{Device, GpuError};

/// Smallest block: a frame of the presets at 500² stages ~0.6 MB.
const MIN_BLOCK: u64 = 256 * 1024;
/// Frames of usage history behind the shrink decision.
const HISTORY: usize = 120;

/// A piece of a ring: buffer and byte range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Region {
    pub buffer: vk::Buffer,
    pub offset: u64,
    pub size: u64,
}

impl Region {
    pub const EMPTY: Region = Region {
        buffer: vk::Buffer::null(),
        offset: 0,
        size: 0,
    };

    /// All of `buffer` (static geometry and tables a method owns).
    pub fn whole(buffer: &Buffer) -> Region {
        Region {
            buffer: buffer.raw(),
            offset: 0,
            size: buffer.size(),
        }
    }
}

struct Block {
    buffer: Buffer,
    used: u64,
}

pub struct LinearRing {
    device: Arc<Device>,
    name: String,
    usage: vk::BufferUsageFlags,
    location: MemoryLocation,
    blocks: Vec<Block>,
    current: usize,
    /// Bytes used per recent frame (for shrinking).
    history: Vec<u64>,
    /// Blocks created so far (growth events), for reports and tests.
    pub blocks_created: usize,
}

fn align_up(x: u64, a: u64) -> u64 {
    x.div_ceil(a) * a
}

impl LinearRing {
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Self {
        Self {
            device: device.clone(),
            name: name.to_string(),
            usage,
            location,
            blocks: Vec::new(),
            current: 0,
            history: Vec::new(),
            blocks_created: 0,
        }
    }

    /// Bytes handed out since the last rewind.
    pub fn used(&self) -> u64 {
        self.blocks.iter().map(|b| b.used).sum()
    }

    /// Total capacity of the blocks.
    pub fn capacity(&self) -> u64 {
        self.blocks.iter().map(|b| b.buffer.size()).sum()
    }

    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    fn add_block(&mut self, size: u64) -> Result<(), GpuError> {
        let buffer = Buffer::new(
            &self.device,
            size,
            self.usage,
            self.location,
            &format!("{} block {}", self.name, self.blocks_created),
        )?;
        self.blocks_created += 1;
        self.blocks.push(Block { buffer, used: 0 });
        Ok(())
    }

    /// `bytes` at an offset that is a multiple of `align` (a power of two). Returns the
    /// region and, for host-visible rings, a pointer to its first byte.
    pub fn allocate(
        &mut self,
        bytes: u64,
        align: u64,
    ) -> Result<(Region, Option<std::ptr::NonNull<u8>>), GpuError> {
        debug_assert!(align.is_power_of_two());
        if bytes == 0 {
            return Ok((Region::EMPTY, None));
        }
        loop {
            if let Some(block) = self.blocks.get_mut(self.current) {
                let offset = align_up(block.used, align);
                if offset + bytes <= block.buffer.size() {
                    block.used = offset + bytes;
                    let region = Region {
                        buffer: block.buffer.raw(),
                        offset,
                        size: bytes,
                    };
                    // SAFETY: offset + bytes lies inside the block's mapping.
                    let ptr = block
                        .buffer
                        .mapped_ptr()
                        .map(|p| unsafe { p.add(offset as usize) });
                    return Ok((region, ptr));
                }
                if self.current + 1 < self.blocks.len() {
                    self.current += 1;
                    continue;
                }
            }
            let last = self.blocks.last().map_or(0, |b| b.buffer.size());
            let size = (bytes + align)
                .next_power_of_two()
                .max(MIN_BLOCK)
                .max(last * 2);
            self.add_block(size)?;
            self.current = self.blocks.len() - 1;
        }
    }

    /// Starts the next use of this ring (its frame's fence has signalled): rewinds, and
    /// replaces the blocks by one when the last frame needed several, or by a smaller one
    /// when the last `HISTORY` frames all needed less than a quarter of it.
    pub fn rewind(&mut self) -> Result<(), GpuError> {
        let used = self.used();
        self.history.push(used);
        if self.history.len() > HISTORY {
            self.history.remove(0);
        }
        let peak = self.history.iter().copied().max().unwrap_or(0);
        let capacity = self.capacity();
        let consolidate = self.blocks.len() > 1;
        let shrink = self.history.len() == HISTORY && capacity > MIN_BLOCK && peak < capacity / 4;
        for b in &mut self.blocks {
            b.used = 0;
        }
        self.current = 0;
        if consolidate || shrink {
            let size = (peak + peak / 2).next_power_of_two().max(MIN_BLOCK);
            // Dropped blocks go to the deferred queue (other frames never use this ring).
            self.blocks.clear();
            self.history.clear();
            self.add_block(size)?;
        }
        Ok(())
    }
}
