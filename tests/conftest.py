"""Session-wide fixtures: one EGL context for every GL test, GL errors checked around each."""
import os

import pytest

os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "false")


@pytest.fixture(scope="session")
def gl_ctx():
    from sdfcore.render import gl_context
    return gl_context()


@pytest.fixture(scope="session")
def renderer(gl_ctx):
    from sdfcore.render import Renderer
    return Renderer(gl_ctx)


@pytest.fixture(autouse=True)
def _gl_errors_checked(request):
    """Any test that used the GL context must leave no GL error behind."""
    yield
    if "gl_ctx" in request.fixturenames or "renderer" in request.fixturenames:
        ctx = request.getfixturevalue("gl_ctx")
        err = ctx.error
        assert err == "GL_NO_ERROR", f"GL error after test: {err}"


@pytest.fixture
def one_thread():
    """One torch thread: a step budget's result does not depend on the load, but its wall time
    does, and two threads on a shared two-core machine wait on each other (47 s against 6 s
    measured for the same 90 steps under load 4)."""
    from sdfcore.mesh.field import torch_threads
    with torch_threads(1):
        yield
