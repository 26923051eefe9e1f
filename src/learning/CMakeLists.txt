# maf_learning: DQNController and ActorController, Q-networks and actors as TorchScript files, and the training loop (`maf train`,
# `maf eval`), on libtorch. The one library that links libtorch, so that the rest builds without it.
find_package(Torch REQUIRED)
maf_library(learning
  SOURCES api.cpp bench_networks.cpp dqn.cpp dqn_controller.cpp evaluate.cpp imitation.cpp model.cpp q_batch.cpp
          online.cpp replay_buffer.cpp session.cpp td3.cpp train.cpp
  PUBLIC maf::sdk maf::swarm
  PRIVATE maf::runtime maf::record torch)
