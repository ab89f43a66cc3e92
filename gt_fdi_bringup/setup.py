from setuptools import find_packages, setup

PACKAGE = "gt_fdi_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "README.md"]),
        (f"share/{PACKAGE}/launch", ["launch/gt_fdi.launch.py", "launch/fleet.launch.py"]),
        (f"share/{PACKAGE}/config", ["config/gt_fdi.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="gt-fdi maintainers",
    maintainer_email="gt-fdi@users.noreply.github.com",
    description="Starts the gt-fdi graph: launch file, graph parameters, one-process graph.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={"console_scripts": ["graph = gt_fdi_bringup.graph:main"]},
)
