#!/usr/bin/python3
"""Makes the TorchScript models of the learning tests with PyTorch (Debian's python3-torch), as a user
would: torch.nn modules, torch.jit.script, torch.jit.save. Run it from this folder to remake them:
    /usr/bin/python3 make_models.py
pytorch_pooled.json holds the Q-values PyTorch computes for a few inputs, which maf must reproduce."""
import json

import torch

torch.manual_seed(7)

pooled = torch.nn.Sequential(torch.nn.Linear(9, 16), torch.nn.ReLU(), torch.nn.Linear(16, 9))
torch.jit.save(torch.jit.script(pooled), "pytorch_pooled.pt")

field = torch.nn.Sequential(torch.nn.Conv2d(1, 2, 12, stride=12), torch.nn.ReLU(), torch.nn.Flatten(),
                            torch.nn.Linear(2 * 7 * 7, 9))
torch.jit.save(torch.jit.script(field), "pytorch_field.pt")

wrong = torch.nn.Linear(9, 4)  # four outputs: not a Q-network of the nine actions
torch.jit.save(torch.jit.script(wrong), "wrong_output.pt")



class BatchOfTwo(torch.nn.Module):
    """Two rows of Q-values whatever the batch: right for the load check's batch of two only."""

    def forward(self, x):
        return x.reshape(-1)[:18].reshape(2, 9)


torch.jit.save(torch.jit.script(BatchOfTwo()), "batch_of_two.pt")

inputs = torch.randn(3, 9)
with torch.no_grad():
    q = pooled(inputs)
json.dump({"inputs": inputs.tolist(), "q_values": q.tolist()}, open("pytorch_pooled.json", "w"), indent=1)
