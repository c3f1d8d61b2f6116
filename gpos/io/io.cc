// gpos/io/io.cc: anchor translation unit for the io library.
namespace gpos::io {
int IoLibraryVersion() { return 1; }
}  // namespace gpos::io
