from setuptools import find_packages, setup

package_name = "usv_drivers"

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
        "Hardware drivers (Teensy PWM bridge over MAVLink, Pixhawk IMU, RTK GPS NMEA) and the"
        " Teensy firmware stand-in."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "teensy_bridge = usv_drivers.teensy_bridge_node:main",
            "teensy_standin = usv_drivers.teensy_standin:main",
            "pixhawk_imu = usv_drivers.pixhawk_imu_node:main",
            "rtk_gps = usv_drivers.rtk_gps_node:main",
        ],
    },
)
