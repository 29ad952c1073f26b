# Solo-12 stands still for 5 s on the standing controller.
duration: 5.0
gait: stand
