//! wgpu renderer for Sylva trees (see the rendering issue); knows nothing of grammars.
