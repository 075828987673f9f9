from glob import glob

from setuptools import find_packages, setup

package_name = "hybrid_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Exechon Robotics Maintainers",
    maintainer_email="maintainers@exechon-robotics.org",
    description="Bring-up of the whole 3+4 hybrid robot stack from one YAML file, the paper's "
    "straight-line experiment end to end (make demo), and rosbag2 (MCAP) record, info and replay.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "bringup = hybrid_bringup.bringup_main:main",
            "demo = hybrid_bringup.demo_main:main",
            "bag_record = hybrid_bringup.bag_record_node:main",
            "bag_info = hybrid_bringup.bag_info_main:main",
            "bag_play = hybrid_bringup.bag_play_node:main",
        ],
    },
)
