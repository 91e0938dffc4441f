from setuptools import find_packages, setup

package_name = "usv_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="USV lake-cleaning team",
    maintainer_email="usv@example.com",
    description=(
        "Hull simulator: 3-DOF dynamics, drag, disturbances, wind and current, thrusters, IMU"
        " and RTK GPS sensors, sim clock."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "simulator = usv_sim.simulator_node:main",
        ],
    },
)
