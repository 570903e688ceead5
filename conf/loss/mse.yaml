# Mean squared error summed over the four maps
name: mse
