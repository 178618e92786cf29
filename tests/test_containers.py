"""The container recipes share one package list and one install script (containers/check builds the OCI
image from them and smoke-tests it; Apptainer is not installable on the CI machine, so the definition file is
checked here for what it runs)."""
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _read(*parts):
    with open(os.path.join(ROOT, *parts)) as fh:
        return fh.read()


def test_apptainer_definition_bootstraps_from_debian_and_runs_the_shared_recipe():
    text = _read("containers", "granslepc.def")
    header = dict(re.findall(r"^(Bootstrap|OSVersion|MirrorURL):\s*(\S+)", text, re.M))
    assert header == {"Bootstrap": "debootstrap", "OSVersion": "bookworm", "MirrorURL": "http://deb.debian.org/debian"}
    files = re.search(r"^%files\n(.*?)\n\n", text, re.M | re.S).group(1).split("\n")
    for line in files:
        source, target = line.split()
        assert os.path.exists(os.path.join(ROOT, source)), source
        assert target.startswith("/src/granslepc/")
    post = re.search(r"^%post\n(.*?)\n\n", text, re.M | re.S).group(1)
    assert "containers/install packages /src/granslepc" in post and "containers/install granslepc /src/granslepc" in post


def test_dockerfile_and_setup_use_the_same_list_and_script():
    docker = _read("containers", "Dockerfile")
    assert "containers/install packages" in docker and "containers/install granslepc" in docker
    assert "run/debian-packages.txt" in _read("containers", "install")
    assert "debian-packages.txt" in _read("run", "setup")
    assert os.access(os.path.join(ROOT, "containers", "install"), os.X_OK)
