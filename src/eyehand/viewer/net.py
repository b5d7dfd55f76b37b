"""Starting the viser server on exactly the port asked for, with what the page offers locked down.

viser, when its port is taken, silently tries the next ones; the viewer checks the port itself
first and verifies the bound port afterwards, so ``--port P`` either serves on P or fails naming P.
"""
from __future__ import annotations

import socket


class ViewerError(RuntimeError):
    """A viewer that cannot start (port in use, bad replay folder); the message says why."""


def _check_port_number(port) -> int:
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise ViewerError(f"--port must be an integer in 1..65535, got {port!r}")
    return port


def check_port_free(host: str, port: int) -> None:
    """Raise :class:`ViewerError` naming ``host:port`` unless a server can listen there now.

    Uses ``SO_REUSEADDR`` like the server will, so a socket in TIME_WAIT does not count as taken
    but any listener does.
    """
    _check_port_number(port)
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise ViewerError(f"--host {host!r} is not an address of this machine: {exc}") from None
    for family, kind, proto, _, addr in infos:
        s = socket.socket(family, kind, proto)
        try:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(addr)
            s.listen(1)
        except OSError as exc:
            raise ViewerError(f"port {port} on {host} is not available ({exc.strerror or exc}); "
                              f"another program is using it: pick another with --port") from None
        finally:
            s.close()


def start_server(host: str, port: int, label: str = "eyehand"):
    """A ``viser.ViserServer`` bound to ``host:port`` (exactly), share button and tunnel disabled.

    Raises :class:`ViewerError` if the port is taken (checked before and after starting viser).
    """
    check_port_free(host, port)
    try:
        import viser
        from viser import _messages
    except ImportError as exc:
        raise ViewerError(f"the viewer needs viser ({exc}): pip install 'eyehand[viewer]'") from None

    server = viser.ViserServer(host=host, port=port, label=label, verbose=False)
    if server.get_port() != port:  # someone took it in between: viser moved on silently
        got = server.get_port()
        server.stop()
        raise ViewerError(f"port {port} on {host} is not available (viser fell back to {got}); "
                          f"pick another with --port")
    # The page offers no share link: a client must not be able to open a public tunnel.
    server.gui.configure_theme(show_share_button=False)
    try:
        server._websock_server.unregister_handler(_messages.ShareUrlRequest)
    except (AssertionError, AttributeError, KeyError):  # pragma: no cover - viser internals moved
        pass
    server.request_share_url = _no_share  # the handler looks the method up at call time
    return server


def _no_share(*_args, **_kwargs):
    return None
