from setuptools import find_packages, setup

package_name = "usv_common"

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
        "Facts every node of the lake-cleaning USV shares (topic names, frames, WGS84 to map "
        "geodesy, GNSS fix semantics, the vehicle model, the mission-file header reader) and "
        "the rclpy helpers of the nodes (typed parameters, QoS, the node main loop, "
        "diagnostics)."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)
