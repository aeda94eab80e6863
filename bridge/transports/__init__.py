"""Transports: how bytes reach a parser (serial ports through pyserial, UDP sockets).
Each module opens with its URL form and quotes it in its errors."""


class TransportError(OSError):
    """A port or socket that could not be opened or that died; quotes the URL form."""
