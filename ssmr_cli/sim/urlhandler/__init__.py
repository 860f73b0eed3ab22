"""The simulator's pyserial URL scheme ``simbytes://`` (its byte servers in this process).

A module ``protocol_<scheme>.py`` here defines ``serial_class_for_url(url) -> (url, cls)``, as
pyserial's own ``protocol_loop.py``; the robot layer puts this package on
``serial.protocol_handler_packages`` (:data:`SIM_URL_HANDLER_PACKAGE`, registered with
:func:`ssmr_cli.links.transport.register_url_handlers`), so the links never import the
simulator.
"""

#: the package holding the simulator's ``protocol_<scheme>.py`` URL handlers
SIM_URL_HANDLER_PACKAGE = "ssmr_cli.sim.urlhandler"
