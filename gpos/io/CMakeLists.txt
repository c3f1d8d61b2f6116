# io: recordings, public RGB-D formats (filled in by the io work).
