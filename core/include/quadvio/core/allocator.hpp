#pragma once
// Allocator settings for programs that run the estimators: call once, first thing in main().
//
// Why: every update of the sliding window builds and solves a fresh Ceres problem, which
// allocates a few MB and frees them again. With glibc's defaults those blocks go back to the
// kernel after each update (heap trimming, and mmap for the large ones), and the next update
// faults the same pages in again. On a virtual machine a page fault is expensive: on the
// 30 s closed-loop hover the process took 69k page faults and 8.2-9.4 s of CPU with the
// defaults, 10.4k faults and 5.2-6.1 s with these settings (docs/backend.md, "Speed").
//
// Library code never calls this (it changes the whole process); quadvio's command line and
// benchmarks do. A program embedding the estimators should do the same or tune its allocator.
namespace quadvio {

/// Keeps freed memory in the process: mmap only for blocks of 16 MB or more, and the heap is
/// trimmed only when 64 MB or more are free at its top. Returns false where this is not glibc
/// or mallopt refuses (nothing else changes then).
bool configureAllocatorForSteadyState();

}  // namespace quadvio
