"""The project's own pyserial URL schemes.

A module ``protocol_<scheme>.py`` here that defines ``serial_class_for_url(url) -> (url, cls)``
makes ``<scheme>://...`` open through :func:`ssmr_cli.links.transport.open_link`
(:func:`~ssmr_cli.links.transport.register_url_handlers` puts this package on
``serial.protocol_handler_packages``). ``cls`` is a :class:`serial.SerialBase` subclass whose
``open()`` reads ``self.portstr`` (the URL), exactly as pyserial's own ``protocol_loop.py``.
"""
