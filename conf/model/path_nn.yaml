# Current_NN / CFD_NN path approximator: python train.py experiment=path_nn model.planner=cfd
_target_: surrogates.models.path_nn.PathNNModule
planner: cfd                 # which exact planner it imitates: current or cfd
name: ${model.planner}_nn
n_waypoints: 130
hidden: 256
layers: 3
lr: 1.0e-3
domain_m: 155.0
