from glob import glob

from setuptools import find_packages, setup

package_name = "epos2_driver"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed", "protocol/*.dcf"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Exechon Robotics Maintainers",
    maintainer_email="maintainers@exechon-robotics.org",
    description="CANopen driver for Maxon EPOS2 drives in Interpolated Position Mode.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "epos2_driver = epos2_driver.driver_node:main",
        ],
    },
)
