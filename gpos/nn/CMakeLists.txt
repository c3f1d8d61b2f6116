# nn: LibTorch modules (the hand/body/bed detector) and their checkpoints.
find_package(OpenSSL REQUIRED)
gpos_add_component(gpos_nn DEPS gpos_core ${TORCH_LIBRARIES} OpenSSL::Crypto)
