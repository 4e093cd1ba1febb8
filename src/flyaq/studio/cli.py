"""The ``studio`` command; ``register(cli)`` adds it to a click group.

``flyaq studio [MISSION.xmi] [--folder DIR] [--port N] [--host H] [--no-browser] [--tiles URL|DIR]`` serves the
studio on 127.0.0.1 (a free port unless ``--port``), prints the URL with its session token and opens it in the
default browser. Files are read and written only inside DIR (default: the current folder); MISSION names a file
in it (a missing one is a new mission saved there), by default ``mission.xmi``.
"""

from __future__ import annotations

import os
import secrets
import socket
from pathlib import Path

import click

from ..errors import FlyaqError

__all__ = ["register", "studio_command", "listen", "hosts_for", "serve_in_thread"]


def listen(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (port 0: a free one); one line on failure."""
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
        sock.listen(64)
    except OSError as exc:
        raise FlyaqError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    return sock


def hosts_for(host: str, port: int) -> list[str]:
    """The Host header values the studio answers to: its address, and localhost for a loopback one."""
    name = f"[{host}]" if ":" in host else host
    hosts = [f"{name}:{port}"]
    if host in ("127.0.0.1", "::1", "localhost"):
        hosts += [f"localhost:{port}", f"127.0.0.1:{port}"]
    return hosts


def serve_in_thread(session, *, token: str, host: str = "127.0.0.1"):
    """The studio over ``session`` served by uvicorn in a daemon thread on a free port, for tests and benchmarks:
    (base URL, a function that stops the server)."""
    import threading

    import uvicorn

    from .app import create_app

    sock = listen(host, 0)
    port = sock.getsockname()[1]
    app = create_app(session, token=token, hosts=hosts_for(host, port))
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="off"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()

    def stop():
        server.should_exit = True
        thread.join(10)
        sock.close()
    return f"http://{host}:{port}/", stop


def _tiles(value):
    if value is None or value == "none":
        return None
    if os.path.isdir(value):
        return ("folder", Path(value))
    from ..export.mapview import tile_spec

    url, _, origin = tile_spec(value)
    return ("url", url, origin)


@click.command("studio")
@click.argument("mission", required=False)
@click.option("--folder", type=click.Path(file_okay=False, exists=True, path_type=Path), default=None,
              help="The only folder the studio reads and writes (default: the current folder).")
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True, help="TCP port (0: a free one).")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to listen on; anything but loopback exposes the studio to the network (the token "
              "still guards it).")
@click.option("--no-browser", is_flag=True, help="Print the URL only; do not open a browser.")
@click.option("--tiles", default=None,
              help="Base map: none (blank, works offline), osm, a tile URL template with {z}/{x}/{y}, or a local "
              "folder of Z/X/Y.png tiles.")
@click.option("--extension", "extensions", multiple=True, type=click.Path(file_okay=False, path_type=Path),
              help="Folder of an extension outside any installed package (holds extension.py and its .ecore files).")
def studio_command(mission, folder, port, host, no_browser, tiles, extensions):
    """Define, plan and watch a mission in the browser (a local web application)."""
    import uvicorn

    from .app import create_app
    from .folder import relative
    from .session import Session

    folder = (folder or Path.cwd()).resolve()
    name = None
    if mission:
        path = Path(os.path.realpath(Path(mission) if Path(mission).is_absolute() else Path.cwd() / mission))
        if folder not in path.parents:
            raise FlyaqError(f"{mission}: outside the studio's folder {folder} (use --folder)")
        name = relative(folder, path)
    tile_config = _tiles(tiles)
    session = Session(folder, mission=name, extension_dirs=extensions)
    sock = listen(host, port)
    port = sock.getsockname()[1]
    token = secrets.token_urlsafe(32)
    app = create_app(session, token=token, hosts=hosts_for(host, port), tiles=tile_config)
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{port}/?token={token}"
    click.echo(f"flyaq studio: {relative(folder, session.path)} in {folder}")
    click.echo(f"open {url}")
    click.echo("stop with Ctrl-C")
    if not no_browser:
        import webbrowser

        webbrowser.open(url)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off"))
    try:
        server.run(sockets=[sock])
    finally:
        session.close()
        sock.close()


def register(cli):
    """Add ``studio`` to the click group ``cli``."""
    cli.add_command(studio_command)
    return cli
