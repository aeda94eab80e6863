"""Pure device protocol parsers and encoders: bytes in, records out (and back again for the
emulators). No I/O here: transports live in :mod:`bridge.transports`."""
