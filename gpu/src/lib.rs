//! irrcache GPU backend (wgpu). Built out in the GPU-foundation issue; nothing here yet.
