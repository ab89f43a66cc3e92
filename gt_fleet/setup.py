from setuptools import find_packages, setup

PACKAGE = "gt_fleet"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "README.md"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="gt-fdi maintainers",
    maintainer_email="gt-fdi@users.noreply.github.com",
    description="gt-fdi fleet nodes (thin adapters over gt_fdi.fleet).",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={"console_scripts": [
        f"fleet_sim_node = {PACKAGE}.sim_node:main",
        f"fleet_fdi_node = {PACKAGE}.fdi_node:main",
    ]},
)
