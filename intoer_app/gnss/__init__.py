"""GNSS over a serial NMEA receiver: pure sentence decoding (``nmea``) and the reader
thread at the edge (``reader``) that keeps the latest fix for each camera frame."""

from intoer_app.gnss.nmea import LineAssembler, NmeaCounters, NmeaDecoder, decode_lines
from intoer_app.gnss.reader import GnssCamera, GnssReader

__all__ = ["GnssCamera", "GnssReader", "LineAssembler", "NmeaCounters", "NmeaDecoder",
           "decode_lines"]
