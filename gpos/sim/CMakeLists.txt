# sim: the digital twin.
