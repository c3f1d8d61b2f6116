// The translation unit that carries gpos_torch_pch, the precompiled <torch/torch.h> (see
// cmake/gpos.cmake, gpos_use_torch_pch). It defines nothing.
