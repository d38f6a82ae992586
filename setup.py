"""ament_python package: `colcon build` + `ros2 run oeg_ros <node>`, or `pip install -e .`."""

from glob import glob

from setuptools import find_packages, setup

package_name = "oeg_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*")),
        ("share/" + package_name + "/msg_schemas", glob("msg_schemas/*.json")),
        ("share/" + package_name + "/data/rovers", glob("data/rovers/*")),
        ("share/" + package_name + "/display_assets", glob("oeg_ros/human/display_assets/*")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    # The display's page, script and style ship inside the package: nothing is loaded from the internet.
    package_data={"oeg_ros.human": ["display_assets/*"], "oeg_ros.human.study": ["assets/*"]},
    install_requires=[
        "setuptools", "unified-planning", "up-fast-downward", "up-symk", "jsonschema", "fastjsonschema", "PyYAML",
        "aiohttp", "scipy", "lemminflect", "inflect",
        "mcap", "mcap-ros2-support", "dask", "distributed",
    ],
    extras_require={"report": ["matplotlib"], "docs": ["mkdocs", "mkdocs-material"]},
    zip_safe=True,
    maintainer="oeg_ros developers",
    maintainer_email="oeg-ros@example.org",
    description="Online explanation generation (model reconciliation) for ROS 2",
    license="Apache-2.0",
    tests_require=["pytest"],
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "oeg = oeg_ros.tools.cli:main",
            "rover_executor = oeg_ros.ros.executor:main",
            "explainer = oeg_ros.ros.explainer:main",
            "mock_human = oeg_ros.ros.mock_human:main",
            "plansys2_bridge = oeg_ros.ros.plansys2_bridge:main",
            "plansys2_executor_sim = oeg_ros.ros.plansys2_executor:main",
            "recorder = oeg_ros.ros.recorder:main",
            "display = oeg_ros.ros.display:main",
        ],
    },
)
