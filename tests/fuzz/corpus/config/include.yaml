include: [config.yaml, missing.yaml]
refiner: {loss: huber}
