from glob import glob

from setuptools import find_packages, setup

package_name = "usv_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # The operator station's page: served by the node itself (no internet at the lake).
    package_data={package_name: ["operator_web/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        # The parameter files and bundled missions stay at the top of the repository (one
        # place); installed here so that launch files on the boat find them.
        ("share/" + package_name + "/config", glob("../config/*.yaml")),
        ("share/" + package_name + "/config/missions", glob("../config/missions/*")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="USV lake-cleaning team",
    maintainer_email="usv@example.com",
    description=(
        "Bring-up of the lake-cleaning USV: the node graph of a run, launch files for the "
        "simulation and the boat, the simulated-mission runner, offline evaluation of "
        "recorded runs, and the parameter files."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "mission = usv_bringup.mission_runner:main",
            "evaluate = usv_bringup.evaluate:main",
            "fleet_coordinator = usv_bringup.fleet_coordinator:main",
            "identify = usv_bringup.identify:main",
            "operator_station = usv_bringup.operator_station:main",
            "stack_host = usv_bringup.stack_host:main",
        ],
    },
)
